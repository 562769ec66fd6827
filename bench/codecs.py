"""Lossless image codecs for the job log, on the synthetic cell's frames and the real D435 colour frame.

    ./dev bench codecs [--frames 6] [--repeat 5]

One core (codec threads pinned to 1), every ratio from the same run. For each
codec and image: encode and decode ms per image (median), compressed bytes, the
ratio to the raw bytes, and whether the decoded image is bit-identical. Colour:
the synthetic cell at 848x480 and the real D435 frame of tests/data (640x480,
its native size, so no resampling smooths its sensor noise), and the same two as the
YUYV a D435i's imager sends (`cell/camera/yuyv.py`), what format 2 logs. Depth: the
synthetic cell's D435i noise model only (no real depth frame is shipped).
The last table puts each way of writing a whole frame (its YUYV and its depth)
against the log writer's budget of docs/log-format.md: 5 ms of CPU and 0.75x
format 1's bytes, and says whether Foxglove can show both images.
"""

from __future__ import annotations

import argparse
import base64
import hashlib
import os
import statistics
import struct
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import imagecodecs  # noqa: E402
import lz4.frame  # noqa: E402
import numpy as np  # noqa: E402
import rvl  # noqa: E402
import zstandard  # noqa: E402
from isal import isal_zlib  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from frames import real_colour, synthetic_frames  # noqa: E402

from cell.camera.yuyv import bgr_to_yuyv, yuyv_to_bgr  # noqa: E402  the synthetic imager's YUYV
from cell.joblog.foxglove import png_bgr8  # noqa: E402  the log's own colour encoder (fpng)

cv2.setNumThreads(1)


def _raw(codec):
    """A byte codec applied to the image's raw bytes."""
    def encode(image):
        return codec[0](np.ascontiguousarray(image).tobytes())

    def decode(data, like):
        return np.frombuffer(codec[1](data), dtype=like.dtype).reshape(like.shape)
    return encode, decode


_ZSTD1 = (zstandard.ZstdCompressor(level=1).compress, zstandard.ZstdDecompressor().decompress)
#: format 1: the image as base64 text inside JSON, in a zstd level 3 chunk
_BASE64_ZSTD3 = (lambda b: zstandard.ZstdCompressor(level=3).compress(base64.b64encode(b)),
                 lambda d: base64.b64decode(zstandard.ZstdDecompressor().decompress(d)))
_ZSTD3 = (zstandard.ZstdCompressor(level=3).compress, zstandard.ZstdDecompressor().decompress)
_LZ4 = (lambda b: lz4.frame.compress(b, compression_level=0), lz4.frame.decompress)
_RVL = (rvl.compress, rvl.decompress)


def _png(image):
    ok, data = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    return data.tobytes()


def _png_decode(data, like):
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)


def _png_rle_up(image):  # libpng's fastest settings that still compress: one filter (up), run-length matches
    ok, data = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_STRATEGY,
                                            cv2.IMWRITE_PNG_STRATEGY_RLE, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_UP])
    return data.tobytes()


def _png_chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", isal_zlib.crc32(data, isal_zlib.crc32(tag)))


def _png_sub_isal(image):
    """A PNG made here from native steps that all release the GIL: OpenCV's swap, numpy's sub filter, ISA-L's
    deflate level 1 and CRC-32."""
    height, width, _ = image.shape
    rgb = cv2.cvtColor(image, cv2.COLOR_BGR2RGB).reshape(height, width * 3)
    rows = np.empty((height, width * 3 + 1), np.uint8)
    rows[:, 0] = 1  # filter type 1, sub: each byte minus the byte of the pixel to its left
    rows[:, 1:4] = rgb[:, :3]
    np.subtract(rgb[:, 3:], rgb[:, :-3], out=rows[:, 4:])
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
            + _png_chunk(b"IDAT", isal_zlib.compress(rows, 1)) + _png_chunk(b"IEND", b""))


def _fpng_zstd(image):  # what a zstd chunk around the PNG would add
    return _ZSTD1[0](png_bgr8(image))


def _fpng_zstd_decode(data, like):
    return _png_decode(_ZSTD1[1](data), like)


def _jxl(image):
    return imagecodecs.jpegxl_encode(image, lossless=True, effort=1, numthreads=1)


def _jxl_decode(data, like):
    return imagecodecs.jpegxl_decode(data, numthreads=1)


def _jxl_bgr(image):  # JPEG-XL holds RGB: the channel swap is part of the cost
    return _jxl(np.ascontiguousarray(image[:, :, ::-1]))


def _jxl_bgr_decode(data, like):
    return np.ascontiguousarray(_jxl_decode(data, like)[:, :, ::-1])


def _webp(image):
    return imagecodecs.webp_encode(np.ascontiguousarray(image[:, :, ::-1]), lossless=True, level=0, method=0)


def _webp_decode(data, like):
    return np.ascontiguousarray(imagecodecs.webp_decode(data)[:, :, ::-1])


#: the byte compressors, the same for both images (they see bytes, not pixels)
BYTES = {
    "base64+zstd-3 (fmt 1)": _raw(_BASE64_ZSTD3),
    "raw+zstd-1": _raw(_ZSTD1),
    "raw+zstd-3": _raw(_ZSTD3),
    "raw+lz4": _raw(_LZ4),
}
COLOUR = {
    **BYTES,
    "png (fpng, fmt 2)": (png_bgr8, _png_decode),
    "png (fpng)+zstd-1": (_fpng_zstd, _fpng_zstd_decode),
    "png-1 (cv2)": (_png, _png_decode),
    "png-1 rle up (cv2)": (_png_rle_up, _png_decode),
    "png sub+isal-1": (_png_sub_isal, _png_decode),
    "jpeg-xl lossless e1": (_jxl_bgr, _jxl_bgr_decode),
    "webp lossless m0": (_webp, _webp_decode),
}
DEPTH = {
    **BYTES,
    "rvl": _raw(_RVL),
    "png-1 (cv2)": (_png, _png_decode),
    "jpeg-xl lossless e1": (_jxl, _jxl_decode),
}


def _zstd(level, **params):
    """zstd at `level`, with some of its parameters changed (a larger hash table, a shorter minimum match)."""
    if params:
        settings = zstandard.ZstdCompressionParameters.from_level(level, **params)
        return zstandard.ZstdCompressor(compression_params=settings).compress
    return zstandard.ZstdCompressor(level=level).compress


#: what the writer could do with one frame's two images (the camera's YUYV and z16): (colour, depth)
#: encoders over the images' raw bytes or the images, and whether Foxglove shows both. Foxglove reads
#: MCAP chunks in zstd or lz4 and image payloads raw or as PNG, JPEG, WebP, AVIF: not RVL nor JPEG-XL
FRAME_CODECS = {
    **{f"zstd {level} both": (_zstd(level), _zstd(level), True) for level in (3, 2, 1, -1, -2, -4)},
    "zstd 1, hash log 16": (_zstd(1, hash_log=16), _zstd(1, hash_log=16), True),
    "zstd 1, min match 5": (_zstd(1, min_match=5), _zstd(1, min_match=5), True),
    "lz4 both": (_LZ4[0], _LZ4[0], True),
    "png colour, zstd 1 depth": ("png", _zstd(1), True),
    "zstd 1 colour, rvl depth": (_zstd(1), rvl.compress, False),
    "zstd 1 colour, jpeg-xl depth": (_zstd(1), "jxl", False),
}
#: the writer's budget for one 848x480 frame: CPU ms, and bytes against format 1's
WRITER_MS, WRITER_BYTES_RATIO = 5.0, 0.75


def _frame_encoder(codec, image):
    if codec == "png":
        return lambda: png_bgr8(yuyv_to_bgr(image))  # a PNG holds the BGR image made of the YUYV
    if codec == "jxl":
        return lambda: _jxl(image)
    data = np.ascontiguousarray(image).tobytes()
    return lambda: codec(data)


def _best_ms(run, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t)
    return min(times) * 1e3, len(out)


def frame_table(frames, repeat):
    """Each way to write a frame's two images, against the writer's CPU and byte budget.

    The ms are encode time plus sha256 of the images' bytes (the hash chain, format 2); format 1's
    bytes are base64 inside JSON in a zstd-3 chunk, of the BGR image the tracker saw and of the depth.
    Minimum over the repeats, so that the load of this machine weighs least."""
    yuyv = [bgr_to_yuyv(c) for c, _ in frames]
    depth = [d for _, d in frames]
    fmt1 = np.mean([len(_BASE64_ZSTD3[0](yuyv_to_bgr(y).tobytes())) + len(_BASE64_ZSTD3[0](d.tobytes()))
                    for y, d in zip(yuyv, depth)])
    hash_ms = np.mean([_best_ms(lambda: (hashlib.sha256(y.tobytes()).digest(), hashlib.sha256(d.tobytes()).digest()),
                                repeat)[0] for y, d in zip(yuyv, depth)])
    print(f"\none frame's colour (yuyv) and depth (z16), synthetic cell 848x480, {len(frames)} frames: format 1 "
          f"{fmt1 / 1e3:.0f} kB a frame; the writer's budget: {WRITER_MS:g} ms of CPU, "
          f"{WRITER_BYTES_RATIO:g}x format 1 = {WRITER_BYTES_RATIO * fmt1 / 1e3:.0f} kB; sha256 of both images "
          f"{hash_ms:.2f} ms, counted in every row")
    print(f"  {'colour, depth':30s} {'ms':>6s} {'kB':>6s} {'x fmt 1':>8s}  {'ms ok':5s} {'kB ok':5s} foxglove shows both")
    for name, (colour, dep, foxglove) in FRAME_CODECS.items():
        results = [(_best_ms(_frame_encoder(colour, y), repeat), _best_ms(_frame_encoder(dep, d), repeat))
                   for y, d in zip(yuyv, depth)]
        ms = hash_ms + np.mean([c[0] + z[0] for c, z in results])
        size = np.mean([c[1] + z[1] for c, z in results])
        print(f"  {name:30s} {ms:6.2f} {size / 1e3:6.0f} {size / fmt1:8.3f}  {'yes' if ms <= WRITER_MS else 'no':5s} "
              f"{'yes' if size <= WRITER_BYTES_RATIO * fmt1 else 'no':5s} {'yes' if foxglove else 'no'}")


def measure(codec, images, repeat):
    encode, decode = codec
    enc, dec, sizes, exact = [], [], [], True
    for image in images:
        for _ in range(repeat):
            t = time.perf_counter()
            data = encode(image)
            enc.append(time.perf_counter() - t)
            t = time.perf_counter()
            back = decode(data, image)
            dec.append(time.perf_counter() - t)
        sizes.append(len(data))
        exact &= back.dtype == image.dtype and back.shape == image.shape and back.tobytes() == image.tobytes()
    return statistics.median(enc) * 1e3, statistics.median(dec) * 1e3, statistics.mean(sizes), exact


def table(title, codecs, images, repeat):
    raw = images[0].nbytes
    print(f"\n{title}: {len(images)} image(s) of {raw / 1e3:.0f} kB raw")
    print(f"  {'codec':22s} {'enc ms':>7s} {'dec ms':>7s} {'kB':>7s} {'ratio':>6s}  exact")
    for name, codec in codecs.items():
        e, d, size, exact = measure(codec, images, repeat)
        print(f"  {name:22s} {e:7.2f} {d:7.2f} {size / 1e3:7.0f} {size / raw:6.3f}  {'yes' if exact else 'NO'}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    frames = synthetic_frames(848, 480, args.frames)
    table("colour bgr8, synthetic cell 848x480", COLOUR, [c for c, _ in frames], args.repeat)
    table("colour bgr8, real D435 frame 640x480", COLOUR, [real_colour(640, 480)], args.repeat * args.frames)
    # the imager's own bytes (format 2's colour of a YUYV camera): 2/3 of the BGR image's, the kB comparable above
    table("colour yuyv (the imager's bytes), synthetic cell 848x480", BYTES, [bgr_to_yuyv(c) for c, _ in frames],
          args.repeat)
    table("colour yuyv, real D435 frame 640x480", BYTES, [bgr_to_yuyv(real_colour(640, 480))],
          args.repeat * args.frames)
    table("depth z16, synthetic cell 848x480 (D435i noise model)", DEPTH, [d for _, d in frames], args.repeat)
    frame_table(frames, args.repeat)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
