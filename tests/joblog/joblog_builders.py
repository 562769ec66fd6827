"""Small synthetic job logs for the joblog tests, and a tamperer that rewrites a log as valid MCAP."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from cell.camera.yuyv import yuyv_to_bgr
from cell.joblog.scan import RawMessage, Scan
from cell.joblog.verify import log_format as format_of
from cell.joblog.writer import JobLogWriter, library, register_channels
from cell.joblog.reader import LogContents
from cell.values import Calibration, Extrinsics, Frame, GripperReply, Intrinsics, Shape, transform_points

JOB_TEXT = "# a job\nname: synthetic\ndlo: DLO8\nexperiment: quadratic\ndescription: café ünïcode\n"
COLOR_INTRINSICS = Intrinsics(64, 48, 31.7, 23.9, 61.25, 61.5, "inverse_brown_conrady", (0.11, -0.2, 1e-3, -0.0, 2.5e-17))
DEPTH_INTRINSICS = Intrinsics(64, 48, 32.1, 24.2, 58.0, 58.0, "brown_conrady", (0.0,) * 5)


def make_frame(index: int, height: int = 48, width: int = 64, yuyv: bool = False) -> Frame:
    """A frame of noise; `yuyv`: its colour the YUYV bytes a D435i sends and librealsense's BGR of them."""
    rng = np.random.default_rng(index)
    rotation = np.array([[0.9999, -0.0102, 0.0031], [0.0102, 0.9999, 0.0007], [-0.0031, -0.0007, 0.99999]])
    color_bgr = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
    color_yuyv = rng.integers(0, 256, (height, width, 2), dtype=np.uint8) if yuyv else None
    return Frame(
        index=index,
        timestamp_ms=1000.0 + index * 33.333333333333336,
        color_bgr=yuyv_to_bgr(color_yuyv) if yuyv else color_bgr,
        color_yuyv=color_yuyv,
        depth_z16=rng.integers(0, 65536, (height, width), dtype=np.uint16),
        depth_scale_m=0.0010000000474974513,
        color_intrinsics=COLOR_INTRINSICS,
        depth_intrinsics=DEPTH_INTRINSICS,
        depth_to_color=Extrinsics(rotation, np.array([0.0150, -0.0001, 0.0003])),
        depth_aligned=index % 2 == 1,
    )


def make_reply(index: int) -> GripperReply:
    """Grip points near the ends of `make_shape`'s curve, a few millimetres off; every other
    reply carries the DLO's directions at the grip points, as one from a robot reporting its
    grippers' orientation would."""
    rng = np.random.default_rng(1000 + index)
    right, left = shape_points_base(index, 2) + rng.normal(size=(2, 3)) * 0.003
    tangents = rng.normal(size=(2, 3))
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    reply = GripperReply(right, left, phase=2, status=0, rtt_ms=float(rng.uniform(0.5, 4.0)),
                         t_monotonic_s=123.456 + index / 30)
    if index % 2:
        reply = replace(reply, right_tangent_base=tangents[0], left_tangent_base=tangents[1])
    return reply


def shape_points_base(index: int, n: int) -> np.ndarray:
    """A DLO held 20 cm apart, swinging slowly in y as the frames go by (base frame, metres)."""
    x = np.linspace(0.3, 0.5, n)
    return np.stack([x, 0.02 * np.sin((x - 0.3) * np.pi / 0.2) * np.cos(index / 5), 0.1 + 0.05 * x], axis=1)


def make_shape(index: int, status: str = "tracked", shift: float = 0.0) -> Shape:
    """A shape with values that are hard to round-trip: thirds, subnormals, -0.0, inf and NaNs."""
    rng = np.random.default_rng(2000 + index)
    n = 0 if status == "lost" else 100
    points_base = shape_points_base(index, n) + shift
    points_cam = rng.normal(size=(n, 3)) / 3.0
    if n:
        points_cam[0] = [-0.0, 5e-324, 1 / 3]
    coeffs = rng.normal(size=5) * 1e-7
    return Shape(
        frame_index=index, status=status, points_cam_m=points_cam, points_base_m=points_base,
        pixels=rng.uniform(0, 640, size=(n, 2)), coeffs_y=coeffs, coeffs_z=coeffs[::-1].copy(),
        fit_to_cam=np.eye(4) + rng.normal(size=(4, 4)) * 1e-3,
        amse_xy_cm2=float("nan") if status == "lost" else 0.045 + index * 1e-3,
        amse_xz_cm2=float("inf") if status == "lost" else 1.5 + index * 1e-2,
        counts={"mask_px": 1234 + index, "cloud_points": 87},
        latency_ms={"segment": 3.2 + index, "fit": 12.125, "total": 20.5 + index},
        message="" if status == "tracked" else f"{status} at frame {index}",
    )


def make_calibration() -> Calibration:
    cam_to_base = np.array([[0.0, -1.0, 0.0, 0.31], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.54], [0, 0, 0, 1.0]])
    return Calibration(cam_to_base, marker_to_cam=np.eye(4), reprojection_px=0.21, frames_used=10)


def status_of(index: int) -> str:
    return "lost" if index % 7 == 6 else ("degraded" if index % 5 == 4 else "tracked")


@dataclass
class Written:
    path: Path
    frames: list[Frame] = field(default_factory=list)
    replies: list[GripperReply] = field(default_factory=list)
    shapes: list[Shape] = field(default_factory=list)
    digest: str = ""


#: Both formats the reader reads; tests of the reader and the audit run on each.
FORMATS = (1, 2)
#: (log format, format 2's colour codec) of every kind of log the reader takes
VARIANTS = ((1, "raw"), (2, "yuyv"), (2, "png"), (2, "raw"))


def write_log(path: Path, frames: int = 4, compression: str = "zstd", seal: bool = True,
              size: tuple[int, int] = (48, 64), job_path: str = "jobs/synthetic.yaml",
              job_text: str = JOB_TEXT, log_format: int = 2, color_codec: str = "png") -> Written:
    """A job log as the supervisor writes one: calibration, then frame, reply, shape per frame.

    `color_codec="raw"`: format 2 as written before its colour became a PNG; "yuyv": frames from a YUYV camera.
    """
    written = Written(Path(path))
    writer = JobLogWriter(path, job_path, job_text, compression=compression, min_free_bytes=0,
                          log_format=log_format, color_codec=color_codec)
    writer.write_transition("idle", "calibrating", "start")
    writer.write_calibration(make_calibration())
    writer.write_transition("calibrating", "tracking", "calibrated")
    for index in range(frames):
        frame = make_frame(index, *size, yuyv=color_codec == "yuyv" and log_format == 2)
        reply, shape = make_reply(index), make_shape(index, status_of(index))
        writer.write_frame(frame)
        writer.write_gripper(reply)
        writer.write_shape(shape)
        writer.flush()
        written.frames.append(frame)
        written.replies.append(reply)
        written.shapes.append(shape)
    writer.write_event("warning", "a warning with \"quotes\" and a newline\nin it")
    if seal:
        written.digest = writer.seal("completed", 0)
    else:
        writer.close()
    return written


def raw_messages(path: Path) -> list[RawMessage]:
    scan = Scan(path)
    messages = list(scan.messages())
    assert not scan.problems, scan.problems
    return messages


def rewrite(source: Path, target: Path, change: Callable[[list[RawMessage]], list[RawMessage]]) -> list[RawMessage]:
    """A tamperer who knows MCAP: rewrites the log's messages, changed, as a valid file with fresh CRCs."""
    version = log_format_of(source)
    messages = change(raw_messages(source))
    with open(target, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD, index_types=IndexType.ALL, enable_data_crcs=True)
        writer.start(profile="", library=library(version))
        ids = register_channels(writer, version)
        for m in messages:
            writer.add_message(ids[m.topic], log_time=m.log_time_ns, data=m.payload, publish_time=m.publish_time_ns,
                               sequence=m.sequence)
        writer.finish()
    return messages


def log_format_of(path: Path) -> int:
    scan = Scan(path)
    for _ in scan.messages():
        break
    return format_of(path, scan.library)


def flip_payload_byte(message: RawMessage, position: int) -> RawMessage:
    """The message with one byte of its payload changed, keeping it valid JSON where possible."""
    data = bytearray(message.payload)
    # Change a digit or letter into another of its kind, so that the payload still parses.
    byte = data[position]
    if 48 <= byte <= 57:
        data[position] = 48 + (byte - 48 + 1) % 10
    elif 97 <= byte <= 122:
        data[position] = 97 + (byte - 97 + 1) % 26
    else:
        data[position] ^= 0x01
    return replace(message, payload=bytes(data))


def toy_tracker(calibration, scale: float = 1.0):
    """A deterministic stand-in for the tracker: a line between the grippers bent by the image's brightness."""

    def track(frame: Frame, grippers: GripperReply) -> Shape:
        t = np.linspace(0.0, 1.0, 20)[:, None]
        sag_m = scale * float(frame.color_bgr.mean()) / 255.0 * 0.05 + float(frame.depth_z16[0, 0]) * 1e-9
        base = grippers.right_base_m * (1 - t) + grippers.left_base_m * t
        base[:, 2] -= sag_m * np.sin(np.pi * t[:, 0])
        cam = transform_points(np.linalg.inv(calibration.cam_to_base), base)
        return Shape(frame.index, "tracked", cam, base, cam[:, :2] * 600 + 320, np.polyfit(base[:, 0] + t[:, 0], base[:, 1], 4),
                     np.polyfit(base[:, 0] + t[:, 0], base[:, 2], 4), np.eye(4), sag_m * 100, sag_m * 10,
                     {"points": 20}, {"total": 1.0}, "")

    return track


def write_tracked_log(path: Path, frames: int = 4, log_format: int = 2) -> Path:
    track = toy_tracker(make_calibration())
    with JobLogWriter(path, "jobs/toy.yaml", "name: toy\n", min_free_bytes=0, log_format=log_format) as writer:
        writer.write_calibration(make_calibration())
        for index in range(frames):
            frame, reply = make_frame(index), make_reply(index)
            writer.write_frame(frame)
            writer.write_gripper(reply)
            shape = track(frame, reply)
            writer.write_shape(replace(shape, latency_ms={"total": 17.0 + index}))  # timings always differ
            writer.flush()
        writer.seal("completed", 0)
    return path


def from_log(head: LogContents, scale: float = 1.0):
    assert head.job_text == "name: toy\n" and head.frames == []
    return toy_tracker(head.calibration, scale)
