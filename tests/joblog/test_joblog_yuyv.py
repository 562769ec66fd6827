"""Format 2 logs of a YUYV camera: the imager's bytes as a yuyv RawImage, read back with librealsense's BGR of them."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from mcap.reader import make_reader
from joblog_builders import make_frame, write_log

from cell.joblog import channels as ch
from cell.joblog import read_log
from cell.joblog.errors import ContentError
from cell.joblog.records import decode_image
from cell.joblog.scan import Scan
from cell.joblog.writer import JobLogWriter


def test_a_yuyv_log_holds_the_cameras_bytes_in_the_frames_compressed_chunk(tmp_path: Path) -> None:
    written = write_log(tmp_path / "yuyv.mcap", frames=3, size=(48, 64), color_codec="yuyv")
    scan = Scan(written.path)
    colors = [m for m in scan.messages() if m.topic == ch.COLOR]
    assert not scan.problems
    for message, frame in zip(colors, written.frames):
        image = RawImage.FromString(message.payload)
        assert (image.encoding, image.width, image.height, image.step) == ("yuyv", 64, 48, 128)
        assert image.data == frame.color_yuyv.tobytes()
    # colour and depth share the frame's zstd chunk: no chunk of its own, uncompressed, as a PNG has
    with open(written.path, "rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    assert chunks and all(c.compression == "zstd" for c in chunks)
    assert [f.color_bgr.tobytes() for f in read_log(written.path).frames] == [f.color_bgr.tobytes()
                                                                              for f in written.frames]


def test_a_yuyv_log_refuses_a_frame_without_the_cameras_bytes(tmp_path: Path) -> None:
    with JobLogWriter(tmp_path / "job.mcap", "job.yaml", "name: x\n", min_free_bytes=0, color_codec="yuyv") as writer:
        with pytest.raises(ValueError, match="needs the frame's color_yuyv"):
            writer.write_frame(make_frame(0))
        with pytest.raises(ValueError, match=r"\(H, W, 2\) uint8"):
            writer.write_frame(replace(make_frame(1), color_yuyv=np.zeros((48, 64, 3), np.uint8)))
        writer.write_frame(make_frame(2, yuyv=True))


@pytest.mark.parametrize("width, height, why", [(63, 48, "even width"), (8, 3, "groups of 16 pixels")])
def test_a_yuyv_image_librealsense_cannot_decode_exactly_is_refused(width: int, height: int, why: str) -> None:
    message = RawImage(width=width, height=height, encoding="yuyv", step=2 * width, data=bytes(2 * width * height))
    with pytest.raises(ContentError, match=why):
        decode_image(ch.COLOR, message)


def test_yuyv_is_colour_only() -> None:
    message = RawImage(width=16, height=16, encoding="yuyv", step=32, data=bytes(512))
    with pytest.raises(ContentError, match="expected one of"):
        decode_image(ch.DEPTH, message)
