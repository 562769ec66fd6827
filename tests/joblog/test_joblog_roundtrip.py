"""Write a log, read it back: every value bit-exact; the file is standard MCAP Foxglove can open."""

from __future__ import annotations

import base64
import hashlib
import json
import math
import struct
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest
from google.protobuf.json_format import MessageToDict
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_protobuf.decoder import DecoderFactory

from cell.joblog import LogWriteError, read_log
from cell.joblog import channels as ch
from cell.joblog.writer import JobLogWriter, _json
from joblog_builders import FORMATS, JOB_TEXT, VARIANTS, make_calibration, make_frame, make_reply, make_shape, write_log


def same_array(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def same_float(a: float, b: float) -> bool:
    return struct.pack("<d", a) == struct.pack("<d", b)


def assert_same_shape(read, wrote) -> None:
    for name in ("points_cam_m", "points_base_m", "pixels", "coeffs_y", "coeffs_z", "fit_to_cam"):
        assert same_array(getattr(read, name), getattr(wrote, name)), name
    assert same_float(read.amse_xy_cm2, wrote.amse_xy_cm2) and same_float(read.amse_xz_cm2, wrote.amse_xz_cm2)
    assert (read.frame_index, read.status, read.counts, read.message) == (wrote.frame_index, wrote.status, wrote.counts, wrote.message)
    assert read.latency_ms.keys() == wrote.latency_ms.keys()
    assert all(same_float(read.latency_ms[k], wrote.latency_ms[k]) for k in wrote.latency_ms)


@pytest.mark.parametrize("log_format, color_codec", VARIANTS)
@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_round_trip_is_bit_exact(tmp_path: Path, compression: str, log_format: int, color_codec: str) -> None:
    written = write_log(tmp_path / "job.mcap", frames=8, compression=compression, log_format=log_format,
                        color_codec=color_codec)
    log = read_log(written.path)
    assert not log.truncated and log.cut is None
    assert log.job_text == JOB_TEXT and log.job_path == "jobs/synthetic.yaml"
    assert log.job_sha256 == hashlib.sha256(JOB_TEXT.encode()).hexdigest()
    assert {"cell", "python", "numpy", "opencv", "open3d", "sklearn", "pyrealsense2", "numba",
            "platform"} <= log.versions.keys()
    assert same_array(log.calibration.cam_to_base, make_calibration().cam_to_base)
    assert len(log.frames) == 8
    for read, wrote in zip(log.frames, written.frames):
        assert same_array(read.color_bgr, wrote.color_bgr) and same_array(read.depth_z16, wrote.depth_z16)
        if color_codec == "yuyv":  # the camera's own bytes, and the BGR librealsense makes of them
            assert read.color_yuyv is not None and same_array(read.color_yuyv, wrote.color_yuyv)
        else:
            assert read.color_yuyv is None
        assert read.color_bgr.flags.writeable  # a tracker may paint on its input, as on a live frame
        assert (read.index, read.color_intrinsics, read.depth_intrinsics, read.depth_aligned) == (
            wrote.index, wrote.color_intrinsics, wrote.depth_intrinsics, wrote.depth_aligned)
        assert same_float(read.timestamp_ms, wrote.timestamp_ms) and same_float(read.depth_scale_m, wrote.depth_scale_m)
        assert same_array(read.depth_to_color.rotation, wrote.depth_to_color.rotation)
    for index, (reply, shape) in enumerate(zip(written.replies, written.shapes)):
        assert same_array(log.grippers[index].right_base_m, reply.right_base_m)
        assert same_float(log.grippers[index].rtt_ms, reply.rtt_ms) and log.grippers[index].phase == reply.phase
        for name in ("right_tangent_base", "left_tangent_base"):  # where the reply has them, and only there
            read_tangent, wrote_tangent = getattr(log.grippers[index], name), getattr(reply, name)
            assert (read_tangent is None) == (wrote_tangent is None) == (index % 2 == 0), (index, name)
            assert wrote_tangent is None or same_array(read_tangent, wrote_tangent)
        assert_same_shape(log.shapes[index], shape)
    assert [(t.source, t.dest, t.trigger) for t in log.transitions] == [("idle", "calibrating", "start"),
                                                                        ("calibrating", "tracking", "calibrated")]
    assert [(e.level, e.text) for e in log.events] == [("warning", "a warning with \"quotes\" and a newline\nin it")]
    assert log.seal.outcome == "completed" and log.seal.exit_code == 0 and log.seal.records == log.records - 1
    assert log.chain_sha256 == written.digest


def test_special_floats_keep_their_bits(tmp_path: Path) -> None:
    negative_nan = struct.unpack("<d", struct.pack("<Q", 0xFFF8000000000000))[0]
    payload_nan = struct.unpack("<d", struct.pack("<Q", 0x7FF0000000000123))[0]
    base = make_shape(0)
    values = np.array([[negative_nan, payload_nan, -0.0], [math.inf, -math.inf, 5e-324], [1 / 3, 2.0**-1074, 1e308]])
    shape = type(base)(**{**base.__dict__, "points_cam_m": values, "points_base_m": values[::-1].copy(),
                          "amse_xy_cm2": negative_nan,
                          "pixels": np.array([[1.5, 2.5]], dtype=np.float32), "coeffs_y": np.arange(5, dtype=np.int64)})
    with JobLogWriter(tmp_path / "f.mcap", "j.yaml", "x", min_free_bytes=0) as writer:
        writer.write_frame(make_frame(0))
        writer.write_gripper(make_reply(0))
        writer.write_shape(shape)
    assert_same_shape(read_log(tmp_path / "f.mcap").shapes[0], shape)


def test_the_log_holds_the_images_as_delivered_though_the_caller_paints_on_them_after(tmp_path: Path) -> None:
    """The images are encoded on the writer's thread, later: what the caller does to them then is not logged."""
    frame = make_frame(0, 480, 640)
    color, depth = frame.color_bgr.copy(), frame.depth_z16.copy()
    with JobLogWriter(tmp_path / "p.mcap", "j.yaml", "x", min_free_bytes=0) as writer:
        writer.write_frame(frame)
        frame.color_bgr[:] = 0  # a tracker drawing its overlay, a camera reusing its buffer
        frame.depth_z16[:] = 7
        writer.write_gripper(make_reply(0))
        writer.write_shape(make_shape(0))
    (read,) = read_log(tmp_path / "p.mcap").frames
    assert same_array(read.color_bgr, color) and same_array(read.depth_z16, depth)


def test_json_records_keep_every_float_and_refuse_what_json_refuses() -> None:
    """The writer's JSON (orjson, json where orjson does not take the content) reads back bit for bit."""
    rng = np.random.default_rng(7)
    bits = rng.integers(0, 2**64, 20000, dtype=np.uint64, endpoint=False).view(np.float64)
    values = [v for v in bits.tolist() if math.isfinite(v)] + [-0.0, 5e-324, 1e-5, 1e16, 2.0**-1074, 1 / 3]
    back = json.loads(_json({"v": values}))["v"]
    assert [struct.pack("<d", v) for v in back] == [struct.pack("<d", v) for v in values]
    assert json.loads(_json({"text": "lone \udc80 surrogate", "none": None})) == {"text": "lone \udc80 surrogate",
                                                                                  "none": None}
    with pytest.raises(ValueError):
        _json({"x": math.nan})  # never silently a null


@pytest.mark.parametrize("color_codec", ["png", "raw"])
def test_standard_mcap_readers_decode_format_2s_foxglove_channels(tmp_path: Path, color_codec: str) -> None:
    """mcap's reader with mcap-protobuf-support decodes the images with the schemas stored in the file."""
    written = write_log(tmp_path / "job.mcap", frames=3, color_codec=color_codec)
    with open(written.path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        names = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert names[ch.COLOR] == ("foxglove.CompressedImage" if color_codec == "png" else "foxglove.RawImage")
        assert names[ch.DEPTH] == "foxglove.RawImage"
        assert names[ch.TF] == "foxglove.FrameTransform" and names[ch.SHAPE_LINE] == "foxglove.SceneUpdate"
        assert names[ch.EVENTS] == "foxglove.Log"
        native = {ch.COLOR, ch.DEPTH, ch.TF, ch.SHAPE_LINE, ch.EVENTS}
        for channel in summary.channels.values():
            want = ("protobuf", "protobuf") if channel.topic in native else ("jsonschema", "json")
            assert (summary.schemas[channel.schema_id].encoding, channel.message_encoding) == want, channel.topic
        images = [(c.topic, m) for _, c, _, m in reader.iter_decoded_messages(topics=[ch.COLOR, ch.DEPTH])]
    color = [m for t, m in images if t == ch.COLOR][1]
    assert color.frame_id == "camera_color_optical_frame"
    if color_codec == "png":  # a PNG as any decoder reads it (OpenCV's libpng), the camera's pixels exactly
        assert color.format == "png" and color.data.startswith(b"\x89PNG\r\n\x1a\n")
        decoded = cv2.imdecode(np.frombuffer(color.data, np.uint8), cv2.IMREAD_UNCHANGED)
        assert decoded.shape == (48, 64, 3) and decoded.tobytes() == written.frames[1].color_bgr.tobytes()
    else:
        assert (color.encoding, color.width, color.height, color.step) == ("bgr8", 64, 48, 64 * 3)
        assert color.data == written.frames[1].color_bgr.tobytes()
    depth = [m for t, m in images if t == ch.DEPTH][1]
    assert depth.encoding == "16UC1" and depth.data == written.frames[1].depth_z16.astype("<u2").tobytes()
    assert sum(1 for _ in StreamReader(str(written.path)).records) > 0


def test_standard_mcap_readers_and_foxglove_schemas_in_format_1(tmp_path: Path) -> None:
    written = write_log(tmp_path / "job.mcap", frames=3, log_format=1)
    with open(written.path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        schemas = {summary.schemas[c.schema_id].name for c in summary.channels.values() if c.topic.startswith("/camera")}
        assert schemas == {"foxglove.RawImage"}
        names = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert names[ch.TF] == "foxglove.FrameTransform" and names[ch.SHAPE_LINE] == "foxglove.SceneUpdate"
        assert names[ch.EVENTS] == "foxglove.Log"
        assert all(s.encoding == "jsonschema" for s in summary.schemas.values())
        assert all(c.message_encoding == "json" for c in summary.channels.values())
        images = [(channel.topic, json.loads(message.data)) for _, channel, message in reader.iter_messages(topics=[ch.COLOR, ch.DEPTH])]
    color = next(m for t, m in images if t == ch.COLOR and m["frame_index"] == 1)
    assert (color["encoding"], color["width"], color["height"], color["step"]) == ("bgr8", 64, 48, 64 * 3)
    assert base64.b64decode(color["data"]) == written.frames[1].color_bgr.tobytes()
    depth = next(m for t, m in images if t == ch.DEPTH and m["frame_index"] == 1)
    assert depth["encoding"] == "16UC1" and base64.b64decode(depth["data"]) == written.frames[1].depth_z16.astype("<u2").tobytes()
    # mcap's own non-seeking reader reads the file through, record by record
    assert sum(1 for _ in StreamReader(str(written.path)).records) > 0


def _as_dict(message) -> dict:
    """A decoded protobuf message as a dict of Foxglove's field names (zero values left out)."""
    return MessageToDict(message, preserving_proto_field_name=True)


@pytest.mark.parametrize("log_format", FORMATS)
def test_shape_line_and_transforms_for_foxglove(tmp_path: Path, log_format: int) -> None:
    written = write_log(tmp_path / "job.mcap", frames=2, log_format=log_format)
    with open(written.path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        topics = [ch.SHAPE_LINE, ch.TF]
        if log_format == 1:
            messages = [(c.topic, json.loads(m.data)) for _, c, m in reader.iter_messages(topics=topics)]
        else:
            messages = [(c.topic, _as_dict(m)) for _, c, _, m in reader.iter_decoded_messages(topics=topics)]
    lines = [m for topic, m in messages if topic == ch.SHAPE_LINE]
    points = lines[0]["entities"][0]["lines"][0]["points"]
    assert len(points) == 100 and points[0]["x"] == written.shapes[0].points_base_m[0, 0]
    transforms = [m for topic, m in messages if topic == ch.TF]
    base = next(t for t in transforms if t["parent_frame_id"] == "base")
    q = np.array([base["rotation"].get(k, 0.0) for k in "xyzw"])
    # the rotation of cam_to_base is a 180 degree turn about (1, -1, 0)/sqrt(2)
    assert np.allclose(np.abs(q), [np.sqrt(0.5), np.sqrt(0.5), 0, 0])
    assert {k: base["translation"].get(k, 0.0) for k in "xyz"} == {"x": 0.31, "y": 0.0, "z": 0.54}


def test_refuses_to_overwrite_and_names_the_reason(tmp_path: Path) -> None:
    write_log(tmp_path / "job.mcap", frames=1)
    with pytest.raises(LogWriteError, match="already exists") as info:
        JobLogWriter(tmp_path / "job.mcap", "j.yaml", "x", min_free_bytes=0)
    assert info.value.path == str(tmp_path / "job.mcap")
    (tmp_path / "file").write_text("not a directory")
    with pytest.raises(LogWriteError, match="Not a directory"):
        JobLogWriter(tmp_path / "file" / "job.mcap", "j.yaml", "x", min_free_bytes=0)
    with pytest.raises(LogWriteError, match="MiB free"):
        JobLogWriter(tmp_path / "big.mcap", "j.yaml", "x", min_free_bytes=2**62)
    assert not (tmp_path / "big.mcap").exists()


def test_disk_full_mid_job_raises_log_write_error(tmp_path: Path) -> None:
    """A file-size limit makes the kernel refuse writes (EFBIG) the way a full disk does (ENOSPC)."""
    script = textwrap.dedent(f"""
        import resource, signal, sys
        sys.path[:0] = {sys.path!r}
        from joblog_builders import make_frame, make_reply, make_shape
        from cell.joblog import LogWriteError
        from cell.joblog.writer import JobLogWriter, _json
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))
        writer = JobLogWriter({str(tmp_path / "full.mcap")!r}, "j.yaml", "x", compression="none", min_free_bytes=0)
        try:
            for i in range(100):
                writer.write_frame(make_frame(i, 120, 160)); writer.write_gripper(make_reply(i))
                writer.write_shape(make_shape(i)); writer.flush()
        except LogWriteError as exc:
            print("LogWriteError:", exc)
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert "LogWriteError: cannot write job log" in result.stdout, result.stderr
    assert "full.mcap: File too large" in result.stdout


def test_misuse_is_refused(tmp_path: Path) -> None:
    writer = JobLogWriter(tmp_path / "m.mcap", "j.yaml", "x", min_free_bytes=0)
    with pytest.raises(ValueError, match="explicit frame_index"):
        writer.write_gripper(make_reply(0))
    with pytest.raises(ValueError, match="event level"):
        writer.write_event("loud", "x")
    with pytest.raises(ValueError, match="uint16"):
        writer.write_frame(type(make_frame(0))(**{**make_frame(0).__dict__, "depth_z16": np.zeros((4, 4), np.float32)}))
    writer.seal("completed", 0)
    with pytest.raises(LogWriteError, match="already sealed"):
        writer.write_event("info", "late")


def test_a_format_1_log_converts_to_format_2_with_every_value_kept(tmp_path: Path) -> None:
    from cell.joblog.audit import audit
    from cell.joblog.convert import convert

    written = write_log(tmp_path / "old.mcap", frames=3, log_format=1)
    convert(written.path, tmp_path / "new.mcap", log_format=2)
    old, new = read_log(written.path), read_log(tmp_path / "new.mcap")
    assert (old.log_format, new.log_format) == (1, 2) and audit(tmp_path / "new.mcap").ok
    assert [same_array(a.color_bgr, b.color_bgr) and same_array(a.depth_z16, b.depth_z16)
            for a, b in zip(old.frames, new.frames)] == [True] * 3
    assert all(same_array(old.shapes[i].points_base_m, new.shapes[i].points_base_m) for i in old.shapes)
    assert [(e.level, e.text) for e in new.events] == [(e.level, e.text) for e in old.events]
    assert (new.seal.outcome, new.job_text, new.calibration.cam_to_base.tobytes()) == (
        old.seal.outcome, old.job_text, old.calibration.cam_to_base.tobytes())
    assert new.chain_sha256 != old.chain_sha256  # a new log, a new chain


@pytest.mark.parametrize("log_format", FORMATS)
def test_log_times_never_go_back_in_file_order(tmp_path: Path, log_format: int) -> None:
    from joblog_builders import raw_messages

    written = write_log(tmp_path / "job.mcap", frames=6, log_format=log_format)
    times = [m.log_time_ns for m in raw_messages(written.path)]
    assert times == sorted(times)
