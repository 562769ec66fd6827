"""The JSON content of the project's own channels: cell.values to JSON and back.

Decoding trusts nothing: every field is checked for presence, type and shape,
and a failure names the field (a `ContentError`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cell.joblog.codec import Fields, encode_array, encode_float
from cell.joblog.errors import ContentError
from cell.values import DISTORTION_MODELS, Calibration, Extrinsics, GripperReply, Intrinsics, Shape

#: Shape statuses the tracker reports (cell.values TRACKED, DEGRADED, LOST).
SHAPE_STATUSES = ("tracked", "degraded", "lost")
#: Shape fields added after log format 1 (m): optional on decoding
SHAPE_LENGTHS = ("length_m", "held_length_m", "unseen_m")


def encode_intrinsics(intrinsics: Intrinsics) -> dict[str, Any]:
    return {
        "width": int(intrinsics.width),
        "height": int(intrinsics.height),
        "ppx": encode_float(intrinsics.ppx),
        "ppy": encode_float(intrinsics.ppy),
        "fx": encode_float(intrinsics.fx),
        "fy": encode_float(intrinsics.fy),
        "model": str(intrinsics.model),
        "coeffs": [encode_float(c) for c in intrinsics.coeffs],
    }


def decode_intrinsics(fields: Fields) -> Intrinsics:
    model = fields.str("model")
    if model not in DISTORTION_MODELS:
        raise ContentError(f"{fields.where}.model: {model!r} is not a librealsense distortion model")
    coeffs = fields.list("coeffs")
    if len(coeffs) != 5:
        raise ContentError(f"{fields.where}.coeffs: expected 5 coefficients, got {len(coeffs)}")
    coeff_fields = Fields({str(i): c for i, c in enumerate(coeffs)}, f"{fields.where}.coeffs")
    return Intrinsics(
        width=fields.int("width", minimum=0),
        height=fields.int("height", minimum=0),
        ppx=fields.float("ppx"),
        ppy=fields.float("ppy"),
        fx=fields.float("fx"),
        fy=fields.float("fy"),
        model=model,
        coeffs=tuple(coeff_fields.float(str(i)) for i in range(5)),
    )


def encode_extrinsics(extrinsics: Extrinsics) -> dict[str, Any]:
    return {"rotation": encode_array(extrinsics.rotation), "translation_m": encode_array(extrinsics.translation_m)}


def decode_extrinsics(fields: Fields) -> Extrinsics:
    return Extrinsics(rotation=fields.array("rotation", (3, 3)), translation_m=fields.array("translation_m", (3,)))


def encode_frame_meta(frame: Any) -> dict[str, Any]:
    """A Frame's fields other than its two images."""
    return {
        "index": int(frame.index),
        "timestamp_ms": encode_float(frame.timestamp_ms),
        "depth_scale_m": encode_float(frame.depth_scale_m),
        "color_intrinsics": encode_intrinsics(frame.color_intrinsics),
        "depth_intrinsics": encode_intrinsics(frame.depth_intrinsics),
        "depth_to_color": encode_extrinsics(frame.depth_to_color),
        "depth_aligned": bool(frame.depth_aligned),
    }


def decode_frame_meta(fields: Fields) -> dict[str, Any]:
    """Frame keyword arguments except `color_bgr` and `depth_z16`."""
    return {
        "index": fields.int("index", minimum=0),
        "timestamp_ms": fields.float("timestamp_ms"),
        "depth_scale_m": fields.float("depth_scale_m"),
        "color_intrinsics": decode_intrinsics(fields.fields("color_intrinsics")),
        "depth_intrinsics": decode_intrinsics(fields.fields("depth_intrinsics")),
        "depth_to_color": decode_extrinsics(fields.fields("depth_to_color")),
        "depth_aligned": fields.bool("depth_aligned"),
    }


def encode_calibration(calibration: Calibration) -> dict[str, Any]:
    return {
        "cam_to_base": encode_array(calibration.cam_to_base),
        "marker_to_cam": encode_array(calibration.marker_to_cam),
        "reprojection_px": encode_float(calibration.reprojection_px),
        "frames_used": int(calibration.frames_used),
    }


def decode_calibration(fields: Fields) -> Calibration:
    return Calibration(
        cam_to_base=fields.array("cam_to_base", (4, 4)),
        marker_to_cam=fields.array("marker_to_cam", (4, 4)),
        reprojection_px=fields.float("reprojection_px"),
        frames_used=fields.int("frames_used", minimum=0),
    )


def encode_gripper(reply: GripperReply, frame_index: int) -> dict[str, Any]:
    return {
        "frame_index": frame_index,
        "right_base_m": encode_array(reply.right_base_m),
        "left_base_m": encode_array(reply.left_base_m),
        "phase": int(reply.phase),
        "status": int(reply.status),
        "rtt_ms": encode_float(reply.rtt_ms),
        "t_monotonic_s": encode_float(reply.t_monotonic_s),
        # only where the reply has them: a log of replies without directions reads as before
        **{name: encode_array(np.asarray(value, dtype=np.float64))
           for name in _TANGENTS if (value := getattr(reply, name)) is not None},
    }


#: the optional fields of a gripper reply: the DLO's directions at the grip points
_TANGENTS = ("right_tangent_base", "left_tangent_base")


def decode_gripper(fields: Fields) -> tuple[int, GripperReply]:
    """(index of the frame the reply belongs to, the reply)."""
    frame_index = fields.int("frame_index", minimum=0)
    reply = GripperReply(
        right_base_m=fields.array("right_base_m", (3,)),
        left_base_m=fields.array("left_base_m", (3,)),
        phase=fields.int("phase"),
        status=fields.int("status"),
        rtt_ms=fields.float("rtt_ms"),
        t_monotonic_s=fields.float("t_monotonic_s"),
        **{name: fields.array(name, (3,)) for name in _TANGENTS if name in fields.value},
    )
    return frame_index, reply


def encode_shape(shape: Shape) -> dict[str, Any]:
    return {
        "frame_index": int(shape.frame_index),
        "status": str(shape.status),
        "points_cam_m": encode_array(shape.points_cam_m),
        "points_base_m": encode_array(shape.points_base_m),
        "pixels": encode_array(shape.pixels),
        "coeffs_y": encode_array(shape.coeffs_y),
        "coeffs_z": encode_array(shape.coeffs_z),
        "fit_to_cam": encode_array(shape.fit_to_cam),
        "amse_xy_cm2": encode_float(shape.amse_xy_cm2),
        "amse_xz_cm2": encode_float(shape.amse_xz_cm2),
        "counts": {str(k): int(v) for k, v in shape.counts.items()},
        "latency_ms": {str(k): encode_float(v) for k, v in shape.latency_ms.items()},
        "message": str(shape.message),
        **{name: encode_float(getattr(shape, name)) for name in SHAPE_LENGTHS},
    }


def decode_shape(fields: Fields) -> Shape:
    status = fields.str("status")
    if status not in SHAPE_STATUSES:
        raise ContentError(f"{fields.where}.status: {status!r} is not one of {SHAPE_STATUSES}")
    return Shape(
        frame_index=fields.int("frame_index", minimum=0),
        status=status,
        points_cam_m=fields.array("points_cam_m", (None, 3)),
        points_base_m=fields.array("points_base_m", (None, 3)),
        pixels=fields.array("pixels", (None, 2)),
        coeffs_y=fields.array("coeffs_y", (None,)),
        coeffs_z=fields.array("coeffs_z", (None,)),
        fit_to_cam=fields.array("fit_to_cam", (4, 4)),
        amse_xy_cm2=fields.float("amse_xy_cm2"),
        amse_xz_cm2=fields.float("amse_xz_cm2"),
        counts=fields.str_map("counts", "int"),
        latency_ms=fields.str_map("latency_ms", "float"),
        message=fields.str("message"),
        # logs written before these fields existed decode with nan (not known)
        **{name: fields.float(name) if name in fields.value else float("nan") for name in SHAPE_LENGTHS},
    )



@dataclass(frozen=True)
class Truth:
    """The simulated cell's true DLO centreline between the grippers for one frame (m)."""

    frame_index: int
    centreline_base_m: np.ndarray  # (N, 3)
    centreline_cam_m: np.ndarray  # (N, 3)


def encode_truth(truth: Truth) -> dict[str, Any]:
    return {"frame_index": int(truth.frame_index), "centreline_base_m": encode_array(truth.centreline_base_m),
            "centreline_cam_m": encode_array(truth.centreline_cam_m)}


def decode_truth(fields: Fields) -> Truth:
    return Truth(frame_index=fields.int("frame_index", minimum=0),
                 centreline_base_m=fields.array("centreline_base_m", (None, 3)),
                 centreline_cam_m=fields.array("centreline_cam_m", (None, 3)))
