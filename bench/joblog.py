"""Job-log write throughput for 848x480 RGB-D frames, against a plain file write of the same bytes.

    PYTHONPATH=. python bench/joblog.py [--frames 150] [--dir /tmp]

Frames: the D435 colour image in tests/data resized to 848x480 with sensor-like
noise, delivered as a D435i does (the imager's YUYV of it, and librealsense's BGR
of that YUYV: `cell/camera/yuyv.py`), and a depth image of a table plane with
noise and holes (z16, 1 mm units), so that compression sees what a camera
delivers rather than random or flat bytes. Prints, per variant (log format 2 with
the camera's YUYV colour, as `cell run` logs it; format 2 with PNG colour, as for
a camera that delivered BGR; format 2 with raw BGR colour as written before;
format 1): the control loop's time per frame (write_frame +
write_gripper + write_shape + flush), the CPU time the loop's thread spends in
those calls, the sustained rate including the final seal, MB/s of raw image
bytes, bytes on disk per frame (and the ratio to format 1's in the same run) and
the writer thread's CPU ms per frame; then reading speed, and the writer's work
per frame part by part. Unpaced rows measure the writer's capacity (the loop then
waits on the writer thread); rows paced at 30 fps measure what the control loop
pays at the camera's rate.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "joblog"))

from cell.camera.yuyv import bgr_to_yuyv, yuyv_to_bgr  # noqa: E402
from cell.joblog import LogReader  # noqa: E402
from cell.joblog.writer import JobLogWriter  # noqa: E402
from cell.values import Frame  # noqa: E402
from joblog_builders import COLOR_INTRINSICS, make_calibration, make_reply, make_shape  # noqa: E402

#: a real D435 colour frame, in the project (tests/data/README.md: its origin and licence)
SAMPLE = Path(__file__).resolve().parents[1] / "tests" / "data" / "trackdlo_rope_d435.png"
WIDTH, HEIGHT = 848, 480


def camera_frames(count: int) -> list[Frame]:
    """`count` distinct frames (a few noise patterns, cycled)."""
    rng = np.random.default_rng(0)
    sample = SAMPLE
    image = cv2.imread(str(sample))
    base = cv2.resize(image, (WIDTH, HEIGHT), interpolation=cv2.INTER_LINEAR).astype(np.float32)
    rows, cols = np.mgrid[0:HEIGHT, 0:WIDTH]
    plane_mm = 540 + 0.05 * rows - 0.02 * cols
    patterns = []
    for _ in range(8):
        yuyv = bgr_to_yuyv(np.clip(base + rng.normal(0, 2.0, base.shape), 0, 255).astype(np.uint8))
        depth = np.round(plane_mm + rng.normal(0, 1.5, plane_mm.shape)).astype(np.uint16)
        depth[rng.random(depth.shape) < 0.03] = 0
        patterns.append((yuyv_to_bgr(yuyv), depth, yuyv))
    intrinsics = type(COLOR_INTRINSICS)(WIDTH, HEIGHT, 424.6, 239.2, 610.3, 610.1, "inverse_brown_conrady", (0.0,) * 5)
    from cell.values import Extrinsics

    frames = []
    for i in range(count):
        color, depth, yuyv = patterns[i % len(patterns)]
        frames.append(Frame(i, i * 33.3, color, depth, 0.001, intrinsics, intrinsics, Extrinsics.identity(), True,
                            yuyv))
    return frames


def plain_write(path: Path, frames: list[Frame]) -> tuple[float, float]:
    """(seconds per frame in the loop, total seconds) writing the raw image bytes with a flush per frame."""
    loop = 0.0
    start = time.perf_counter()
    with open(path, "wb") as stream:
        for frame in frames:
            t = time.perf_counter()
            stream.write(frame.color_bgr.tobytes())
            stream.write(frame.depth_z16.tobytes())
            stream.flush()
            loop += time.perf_counter() - t
        os.fsync(stream.fileno())
    return loop / len(frames), time.perf_counter() - start


def log_write(path: Path, frames: list[Frame], compression: str, flush: bool, fps: float = 0.0,
              log_format: int = 2, color_codec: str = "png") -> tuple[np.ndarray, float, float, float]:
    """(per-frame loop times in s, total seconds including the seal, the writer thread's CPU s, the loop
    thread's CPU s in the log calls); `fps` > 0 paces the loop like a camera."""
    shapes = [make_shape(i % 50) for i in range(len(frames))]
    replies = [make_reply(i % 50) for i in range(len(frames))]
    times = np.zeros(len(frames))
    start = time.perf_counter()
    writer = JobLogWriter(path, "jobs/bench.yaml", "name: bench\n", compression=compression, min_free_bytes=0,
                          log_format=log_format, color_codec=color_codec)
    writer.write_calibration(make_calibration())
    shapes = [shape.__class__(**{**shape.__dict__, "frame_index": frame.index}) for shape, frame in zip(shapes, frames)]
    caller_cpu = 0.0
    for i, frame in enumerate(frames):
        if fps > 0:
            time.sleep(max(0.0, start + i / fps - time.perf_counter()))
        t, cpu = time.perf_counter(), time.thread_time()
        writer.write_frame(frame)
        writer.write_gripper(replies[i])
        writer.write_shape(shapes[i])
        if flush:
            writer.flush()
        caller_cpu += time.thread_time() - cpu
        times[i] = time.perf_counter() - t
    writer.seal("completed", 0)
    return times, time.perf_counter() - start, writer.cpu_s, caller_cpu


def writer_parts(frame: Frame, shape, repeat: int = 20) -> list[tuple[str, float]]:
    """What format 2's writer thread does per frame of YUYV colour, part by part, and the PNG a BGR camera's colour
    would take instead: (part, ms) on this thread."""
    import hashlib

    import zstandard
    from isal.isal_zlib import crc32

    from cell.joblog import foxglove
    from cell.joblog.content import encode_frame_meta, encode_shape
    from cell.joblog.writer import _json

    images = lambda: (foxglove.raw_image(0, foxglove.COLOR_FRAME, frame.color_yuyv),  # noqa: E731
                      foxglove.raw_image(0, foxglove.DEPTH_FRAME, frame.depth_z16))
    color, depth = images()
    payloads = [color.encode(), depth.encode()]
    chunk = b"".join(payloads)
    compressor = zstandard.ZstdCompressor(level=1)
    compressed = compressor.compress(chunk)
    parts = [("colour (yuyv) and depth RawImages", images),
             ("protobuf encoding", lambda: (color.encode(), depth.encode())),
             ("JSON of the frame and the shape", lambda: (_json(encode_frame_meta(frame)), _json(encode_shape(shape)))),
             ("sha256 of the payloads", lambda: [hashlib.sha256(p).digest() for p in payloads]),
             ("chunk assembly (join)", lambda: b"".join(payloads)),
             ("CRC-32 of the chunk and the data section (ISA-L)", lambda: (crc32(chunk), crc32(compressed))),
             ("zstd level 1 of the frame's chunk", lambda: compressor.compress(chunk))]
    out = []
    for name, work in parts + [("instead, for BGR colour: its PNG (fpng, with BGR to RGB)",
                                lambda: foxglove.png_bgr8(frame.color_bgr))]:
        work()
        start = time.thread_time()
        for _ in range(repeat):
            work()
        out.append((name, (time.thread_time() - start) * 1e3 / repeat))
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--dir", type=Path, default=None, help="where to write (default: a temporary folder)")
    args = parser.parse_args()
    frames = camera_frames(args.frames)
    raw_mb = (frames[0].color_bgr.nbytes + frames[0].depth_z16.nbytes) / 1e6
    print(f"{args.frames} frames of {WIDTH}x{HEIGHT} bgr8 + z16 = {raw_mb:.2f} MB raw each; {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        folder = Path(folder)
        loop_s, total_s = plain_write(folder / "plain.bin", frames)
        base_rate = args.frames / total_s
        print(f"{'variant':<34}{'loop ms/frame':>14}{'p99 ms':>8}{'loop CPU ms':>12}{'frames/s':>10}{'MB/s raw':>10}"
              f"{'MB/frame':>10}{'vs fmt 1':>9}{'vs plain':>9}{'writer CPU ms':>14}")
        print(f"{'plain file write (baseline)':<34}{loop_s * 1e3:>14.2f}{'':>8}{'':>12}{base_rate:>10.1f}"
              f"{base_rate * raw_mb:>10.1f}{raw_mb:>10.2f}{'':>9}{1.0:>9.2f}")
        format_1_bytes = None
        for log_format, codec, compression, fps in ((1, "raw", "zstd", 0), (2, "yuyv", "zstd", 0), (2, "png", "zstd", 0),
                                                    (2, "raw", "zstd", 0), (2, "yuyv", "none", 0),
                                                    (2, "yuyv", "zstd", 30), (2, "png", "zstd", 30),
                                                    (1, "raw", "zstd", 30)):
            path = folder / f"f{log_format}-{codec}-{compression}-{fps}.mcap"
            times, total, cpu_s, caller_s = log_write(path, frames, compression, True, fps, log_format, codec)
            rate, size = args.frames / total, path.stat().st_size
            format_1_bytes = format_1_bytes or size
            name = (f"format {log_format}{f' {codec} colour' if log_format == 2 else ''}, {compression}"
                    f"{f', {fps} fps' if fps else ''}")
            print(f"{name:<34}{times.mean() * 1e3:>14.2f}{np.percentile(times, 99) * 1e3:>8.2f}"
                  f"{caller_s * 1e3 / args.frames:>12.2f}{rate:>10.1f}{rate * raw_mb:>10.1f}"
                  f"{size / 1e6 / args.frames:>10.3f}{size / format_1_bytes:>9.2f}{rate / base_rate:>9.2f}"
                  f"{cpu_s * 1e3 / args.frames:>14.2f}")
        for codec in ("yuyv", "png"):
            start = time.perf_counter()
            count = sum(1 for entry in LogReader(folder / f"f2-{codec}-zstd-0.mcap") if entry.kind == "frame")
            read_s = time.perf_counter() - start
            print(f"read back (verified, format 2 {codec} colour, zstd): {count / read_s:.1f} frames/s, "
                  f"{read_s / count * 1e3:.2f} ms/frame")
    parts = writer_parts(frames[0], make_shape(0))
    print("format 2's writer per frame of YUYV colour, part by part (CPU ms of this thread; the file write comes on "
          "top): " + ", ".join(f"{name} {ms:.2f}" for name, ms in parts[:-1])
          + f"; total {sum(ms for _, ms in parts[:-1]):.2f}; {parts[-1][0]} {parts[-1][1]:.2f}")


if __name__ == "__main__":
    main()
