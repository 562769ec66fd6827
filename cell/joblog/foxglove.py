"""Cell values as Foxglove-native messages: what the job log (format 2) and a live viewer send.

Pure functions from the cell's values to `foxglove.messages` objects (the
Foxglove SDK's own schema classes); `encoded(message)` gives the bytes and the
schema (protobuf, Foxglove's official descriptors) that an MCAP channel or a
Foxglove WebSocket channel declares. Images are lossless (bit-exact): a
camera's YUYV colour as the `yuyv` `RawImage` of its bytes, BGR colour as a PNG
`CompressedImage` (fpng: about as fast as zstd-1 over the raw BGR bytes, 6 to 22 %
fewer bytes, and Foxglove decodes it; bench/codecs.py) or a `bgr8` `RawImage`
(logs written before PNG colour, a live view of them), depth as `16UC1`
little-endian `RawImage` (a 16-bit PNG is shown through the browser's 8-bit
decoder).

Frames: `base` (the robot's), `camera_color_optical_frame`,
`camera_depth_optical_frame`. Times are nanoseconds since the epoch.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import fpng
import numpy as np
from foxglove.messages import (Color, CompressedImage, Duration, FrameTransform, LinePrimitive, LinePrimitiveLineType,
                               Log, LogLevel, Point3, Pose, Quaternion, RawImage, SceneEntity, SceneUpdate, Timestamp,
                               Vector3)
from scipy.spatial.transform import Rotation

BASE_FRAME = "base"
COLOR_FRAME = "camera_color_optical_frame"
DEPTH_FRAME = "camera_depth_optical_frame"

#: Event levels and their foxglove.Log level numbers.
LOG_LEVELS = {"debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}
_LOG_LEVEL_ENUM = {"debug": LogLevel.Debug, "info": LogLevel.Info, "warning": LogLevel.Warning,
                   "error": LogLevel.Error, "fatal": LogLevel.Fatal}

#: Line colours per tracker status (r, g, b); any other status is grey.
STATUS_COLORS = {"tracked": (0.1, 0.8, 0.2), "degraded": (1.0, 0.65, 0.0), "lost": (0.9, 0.1, 0.1)}
_UNKNOWN_COLOR = (0.5, 0.5, 0.5)
#: The tracked line's width in the 3D panel (m).
LINE_THICKNESS_M = 0.006
#: The SceneEntity id of the tracked line (each update replaces the previous one).
SHAPE_ENTITY_ID = "dlo"


@dataclass(frozen=True)
class Encoded:
    """A message as a channel carries it: schema name, schema encoding and data, message bytes."""

    schema_name: str
    schema_encoding: str  # "protobuf"
    schema_data: bytes  # a serialized google.protobuf.FileDescriptorSet
    data: bytes


def encoded(message) -> Encoded:
    """The serialized message and its schema (as `foxglove.Schema` gives it)."""
    schema = message.get_schema()
    return Encoded(schema.name, schema.encoding, bytes(schema.data), message.encode())


def timestamp(log_time_ns: int) -> Timestamp:
    """A Foxglove time from nanoseconds since the epoch."""
    return Timestamp(int(log_time_ns) // 1_000_000_000, int(log_time_ns) % 1_000_000_000)


def image_encoding(image: np.ndarray) -> tuple[str, int]:
    """(Foxglove encoding, bytes per row): bgr8 for (H, W, 3) uint8, yuyv for (H, W, 2) uint8 (Y0 U Y1 V, as a
    D435i sends it), 16UC1 for (H, W) uint16."""
    image = np.asarray(image)
    if image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] in (2, 3):
        return ("bgr8", image.shape[1] * 3) if image.shape[2] == 3 else ("yuyv", image.shape[1] * 2)
    if image.dtype == np.uint16 and image.ndim == 2:
        return "16UC1", image.shape[1] * 2
    raise ValueError(f"an image must be (H, W, 3) or (H, W, 2) uint8 or (H, W) uint16, got {image.shape} {image.dtype}")


def raw_image(log_time_ns: int, frame_id: str, image: np.ndarray) -> RawImage:
    """The image exactly (a copy of its bytes, little-endian for depth)."""
    encoding, step = image_encoding(image)
    data = np.ascontiguousarray(image, dtype="<u2" if encoding == "16UC1" else np.uint8).tobytes()
    height, width = image.shape[:2]
    return RawImage(timestamp=timestamp(log_time_ns), frame_id=frame_id, width=width, height=height,
                    encoding=encoding, step=step, data=data)


def png_bgr8(color_bgr: np.ndarray) -> bytes:
    """A (H, W, 3) uint8 BGR image as an 8-bit RGB PNG (fpng); `cv2.imdecode` gives the same BGR bytes back."""
    encoding, _ = image_encoding(color_bgr)
    if encoding != "bgr8":
        raise ValueError(f"a PNG colour image must be (H, W, 3) uint8, got {color_bgr.shape} {color_bgr.dtype}")
    if color_bgr.size == 0:
        raise ValueError(f"a PNG colour image needs at least one pixel, got {color_bgr.shape}")
    png = fpng.from_ndarray(cv2.cvtColor(np.ascontiguousarray(color_bgr), cv2.COLOR_BGR2RGB))
    if not png:  # fpng says it could not encode by returning nothing
        raise ValueError(f"fpng could not encode a {color_bgr.shape[1]}x{color_bgr.shape[0]} image")
    return png


def png_image(log_time_ns: int, frame_id: str, png: bytes) -> CompressedImage:
    """A colour image already encoded by `png_bgr8`, as Foxglove's CompressedImage."""
    return CompressedImage(timestamp=timestamp(log_time_ns), frame_id=frame_id, data=png, format="png")


def rotation_to_quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a 3x3 rotation matrix (the nearest rotation, if it is not exactly one)."""
    x, y, z, w = Rotation.from_matrix(np.asarray(rotation, dtype=np.float64).reshape(3, 3)).as_quat()
    return float(x), float(y), float(z), float(w)


def frame_transform(log_time_ns: int, parent: str, child: str, rotation: np.ndarray,
                    translation_m: np.ndarray) -> FrameTransform:
    """The pose of `child` in `parent`: p_parent = rotation @ p_child + translation_m."""
    x, y, z, w = rotation_to_quaternion(rotation)
    tx, ty, tz = (float(v) for v in np.asarray(translation_m, dtype=np.float64).reshape(3))
    return FrameTransform(timestamp=timestamp(log_time_ns), parent_frame_id=parent, child_frame_id=child,
                          translation=Vector3(x=tx, y=ty, z=tz), rotation=Quaternion(x=x, y=y, z=z, w=w))


def line_points(points_base_m: np.ndarray) -> np.ndarray:
    """The (N, 3) float64 points that can be drawn: a point the tracker could not place (NaN) is left out."""
    xyz = np.asarray(points_base_m, dtype=np.float64).reshape(-1, 3)
    return xyz[np.isfinite(xyz).all(axis=1)]


def shape_line(log_time_ns: int, status: str, points_base_m: np.ndarray) -> SceneUpdate:
    """The tracked centreline as a SceneUpdate line strip in `base`, coloured by the tracker's status."""
    r, g, b = STATUS_COLORS.get(status, _UNKNOWN_COLOR)
    points = [Point3(x=x, y=y, z=z) for x, y, z in line_points(points_base_m).tolist()]
    lines = []
    if points:
        lines.append(LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=_IDENTITY, thickness=LINE_THICKNESS_M,
                                   scale_invariant=False, points=points, color=Color(r=r, g=g, b=b, a=1.0)))
    entity = SceneEntity(timestamp=timestamp(log_time_ns), frame_id=BASE_FRAME, id=SHAPE_ENTITY_ID,
                         lifetime=Duration(0, 0), frame_locked=False, lines=lines)
    return SceneUpdate(entities=[entity])


def log_message(log_time_ns: int, level: str, text: str) -> Log:
    """An event as foxglove.Log (`level` one of LOG_LEVELS), so Foxglove's Log panel lists it."""
    if level not in _LOG_LEVEL_ENUM:
        raise ValueError(f"event level must be one of {tuple(LOG_LEVELS)}, not {level!r}")
    return Log(timestamp=timestamp(log_time_ns), level=_LOG_LEVEL_ENUM[level], message=str(text), name="cell")


_IDENTITY = Pose(position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))
