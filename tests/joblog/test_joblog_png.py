"""Format 2's colour as PNG: lossless on a real D435 frame, and bad PNG records refused before decoding."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage

from cell.joblog import LogTamperedError, read_log
from cell.joblog import channels as ch
from cell.joblog import foxglove as fx
from cell.joblog.audit import audit
from cell.joblog.errors import ContentError
from cell.joblog.records import decode_image
from cell.joblog.scan import Scan
from joblog_builders import write_log

REAL_FRAME = Path(__file__).resolve().parents[1] / "data" / "trackdlo_rope_d435.png"


def _message(png: bytes, format: str = "png") -> CompressedImage:
    return CompressedImage(data=png, format=format, frame_id=fx.COLOR_FRAME)


def test_a_real_d435_frame_comes_back_bit_exact() -> None:
    color_bgr = cv2.imread(str(REAL_FRAME), cv2.IMREAD_COLOR)
    png = fx.png_bgr8(color_bgr)
    assert len(png) < 0.5 * color_bgr.nbytes  # lossless, and smaller than the camera's bytes
    back = decode_image(ch.COLOR, _message(png))
    assert back.dtype == np.uint8 and back.shape == color_bgr.shape and back.tobytes() == color_bgr.tobytes()
    # an 8-bit RGB PNG: what a browser (Foxglove's Image panel) decodes
    assert png[24:26] == bytes((8, 2))
    rgb = cv2.cvtColor(cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED), cv2.COLOR_BGR2RGB)
    assert rgb.tobytes() == color_bgr[:, :, ::-1].tobytes()


@pytest.mark.parametrize("image", [np.zeros((0, 4, 3), np.uint8), np.zeros((4, 4, 4), np.uint8),
                                   np.zeros((4, 4, 3), np.uint16), np.zeros((4, 4), np.uint8)],
                         ids=["empty", "rgba", "16-bit", "grey"])
def test_the_encoder_refuses_what_is_not_a_bgr8_image(image: np.ndarray) -> None:
    with pytest.raises(ValueError, match="image"):
        fx.png_bgr8(image)


def _with_header(png: bytes, width: int, height: int, bit_depth: int, colour_type: int) -> bytes:
    """The PNG with its IHDR fields replaced (and the chunk's CRC made right again)."""
    body = b"IHDR" + struct.pack(">IIBBBBB", width, height, bit_depth, colour_type, 0, 0, 0)
    return png[:12] + body + struct.pack(">I", zlib.crc32(body)) + png[33:]


def test_bad_png_records_are_refused_with_a_reason() -> None:
    color_bgr = np.random.default_rng(3).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    png = fx.png_bgr8(color_bgr)
    cases = {
        "expected 'png'": _message(png, format="jpeg"),
        "not a PNG": _message(b"GIF89a" + png[6:]),
        "not one a camera streams": _message(_with_header(png, 100_000, 48, 8, 2)),
        "colour type 6": _message(_with_header(png, 64, 48, 8, 6)),
        "bit depth 16": _message(cv2.imencode(".png", color_bgr.astype(np.uint16) * 257)[1].tobytes()),
        "does not decode": _message(png[: len(png) // 2]),
    }
    for reason, message in cases.items():
        with pytest.raises(ContentError, match=reason):
            decode_image(ch.COLOR, message)
    with pytest.raises(ContentError, match="raw images only"):
        decode_image(ch.DEPTH, _message(png))


def test_format_2_logs_with_raw_colour_still_audit_clean(tmp_path: Path) -> None:
    """Format 2 as written before its colour became a PNG (a bgr8 RawImage) reads, audits and is named so."""
    for codec, schema in (("raw", "foxglove.RawImage"), ("png", "foxglove.CompressedImage"),
                          ("yuyv", "foxglove.RawImage")):
        written = write_log(tmp_path / f"{codec}.mcap", frames=3, color_codec=codec)
        scan = Scan(written.path)
        list(scan.messages())
        assert {c.topic: c.schema_name for c in scan.channels.values()}[ch.COLOR] == schema
        report = audit(written.path)
        assert report.ok and report.frames == 3, report.format_report()


def test_a_colour_channel_declared_with_a_schema_no_job_log_uses_is_a_finding(tmp_path: Path) -> None:
    written = write_log(tmp_path / "png.mcap", frames=2)
    data = written.path.read_bytes()
    assert data.count(b"foxglove.CompressedImage") == 2  # the schema record, and its copy in the summary
    (tmp_path / "renamed.mcap").write_bytes(data.replace(b"foxglove.CompressedImage", b"foxglove.XompressedImage"))
    report = audit(tmp_path / "renamed.mcap")
    assert not report.ok
    assert any(f.kind == "channel" and "foxglove.XompressedImage" in f.text for f in report.findings), \
        report.format_report()
    with pytest.raises(LogTamperedError, match="XompressedImage"):
        read_log(tmp_path / "renamed.mcap")
