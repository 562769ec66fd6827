"""Values that cross rooms: the camera, the robot link, the tracker, the log.

They are frozen so that a value handed from one component to the next cannot be
changed behind the receiver's back. Units and frames are in every field name:
`_m` metres, `_mm` millimetres, `_ms` milliseconds, `cam` the colour camera's
optical frame (x right, y down, z forward, as librealsense), `base` the robot
base frame (`wobj0`: x forward, y to the robot's left, z up).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: librealsense distortion model names (rs.distortion), lower case.
DISTORTION_MODELS = (
    "none",
    "modified_brown_conrady",
    "inverse_brown_conrady",
    "ftheta",
    "brown_conrady",
    "kannala_brandt4",
)


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of one stream, as `rs.intrinsics` holds them (pixels)."""

    width: int
    height: int
    ppx: float
    ppy: float
    fx: float
    fy: float
    model: str = "none"
    coeffs: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array([[self.fx, 0.0, self.ppx], [0.0, self.fy, self.ppy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Extrinsics:
    """Rigid transform between two sensors: p_to = rotation @ p_from + translation_m."""

    rotation: np.ndarray  # (3, 3)
    translation_m: np.ndarray  # (3,)

    @staticmethod
    def identity() -> "Extrinsics":
        return Extrinsics(np.eye(3), np.zeros(3))


@dataclass(frozen=True)
class Frame:
    """One synchronised RGB-D frame as the camera delivered it.

    `depth_z16` is the raw depth image in units of `depth_scale_m`, in the depth
    sensor's own pixel grid unless `depth_aligned` says a librealsense `align`
    block has already mapped it onto the colour grid. `color_yuyv` holds the
    colour imager's own bytes when the camera delivered YUYV ((H, W, 2) uint8,
    `cell/camera/yuyv.py`); `color_bgr` is then librealsense's conversion of them.
    """

    index: int
    timestamp_ms: float
    color_bgr: np.ndarray  # (H, W, 3) uint8
    depth_z16: np.ndarray  # (h, w) uint16
    depth_scale_m: float
    color_intrinsics: Intrinsics
    depth_intrinsics: Intrinsics
    depth_to_color: Extrinsics
    depth_aligned: bool = False
    color_yuyv: np.ndarray | None = None  # (H, W, 2) uint8, or None for a camera that delivered rgb8 or bgr8


@dataclass(frozen=True)
class GripperReply:
    """One answer to GRIPPERS (`command = 0`): both grip points in the base frame.

    `right_tangent_base`, `left_tangent_base`: the DLO's direction where each gripper holds
    it (unit vectors, base frame, both pointing from the right gripper towards the left one),
    where the source of the reply knows the grippers' orientation; None where it does not
    (the GRIPPERS reply of the RAPID link carries positions only).
    """

    right_base_m: np.ndarray  # (3,)
    left_base_m: np.ndarray  # (3,)
    phase: int  # protocol.Phase value
    status: int
    rtt_ms: float
    t_monotonic_s: float = 0.0
    right_tangent_base: np.ndarray | None = None  # (3,) unit
    left_tangent_base: np.ndarray | None = None  # (3,) unit


@dataclass(frozen=True)
class Calibration:
    """The camera's pose in the robot base frame: p_base = cam_to_base @ p_cam (A_c^b)."""

    cam_to_base: np.ndarray  # (4, 4)
    marker_to_cam: np.ndarray = field(default_factory=lambda: np.eye(4))  # A_m^c, as detected
    reprojection_px: float = 0.0
    frames_used: int = 0

    @property
    def base_to_cam(self) -> np.ndarray:
        return np.linalg.inv(self.cam_to_base)


def transform_points(matrix_4x4: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a homogeneous transform to (N, 3) points."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    return points @ matrix_4x4[:3, :3].T + matrix_4x4[:3, 3]


#: Per-frame tracker outcome.
TRACKED, DEGRADED, LOST = "tracked", "degraded", "lost"


@dataclass(frozen=True)
class Shape:
    """The tracked DLO centreline of one frame and how it was obtained.

    `points_cam_m`, `points_base_m` and `pixels` hold the `samples` points of the
    fitted curve (empty when `status` is LOST). `coeffs_y`, `coeffs_z` are the
    degree-4 polynomial coefficients (lowest power first) of y(x) and z(x) in the
    fitting frame `fit_to_cam` (metres); the curve model has none (empty arrays,
    `fit_to_cam` the identity, AMSE nan). `counts` holds the number of pixels or
    points that survived each stage; `latency_ms` the time each stage took.
    """

    frame_index: int
    status: str
    points_cam_m: np.ndarray  # (N, 3)
    points_base_m: np.ndarray  # (N, 3)
    pixels: np.ndarray  # (N, 2) colour-image pixel coordinates
    coeffs_y: np.ndarray  # (degree + 1,)
    coeffs_z: np.ndarray  # (degree + 1,)
    fit_to_cam: np.ndarray  # (4, 4)
    amse_xy_cm2: float
    amse_xz_cm2: float
    counts: dict[str, int] = field(default_factory=dict)
    latency_ms: dict[str, float] = field(default_factory=dict)
    message: str = ""
    length_m: float = float("nan")  # arc length of the points
    held_length_m: float = float("nan")  # the DLO's length between the grip points, where known
    unseen_m: float = float("nan")  # the longest stretch of the points with no cloud point near it
