"""The moving things around the DLO: the gripper fingers and housings at the two
clamps, and the job's scripted occluders at a given time (base frame, metres).

Occluders sit at a fraction of the held DLO's arc length (0 at the right
gripper, 1 at the left) that slides linearly from `from_fraction` to
`to_fraction` over [start_s, end_s]; outside that window they are absent:
- `hand`: a skin-coloured palm resting on the DLO, its forearm reaching in from
  the operator's side of the table (+x, away from the robot);
- `box`: a box resting on the DLO (the thesis's black one, cardboard where black
  would pass the DLO's own colour band);
- `same_colour_above`: a box of the DLO's own colour 4 cm above it;
- `same_colour_touching`: the same box resting on it;
- `arm`: a robot arm link from the nearer gripper over the DLO up to the fraction, on the
  camera's line of sight to it (thesis figure 4.5a).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cell.job import Occluder
from cell.sim.geometry import pose
from cell.sim.palette import ARM_BGR, GRIPPER_BGR, SKIN_BGR
from cell.sim.shading import Material

UP = np.array([0.0, 0.0, 1.0])
#: Finger and housing boxes in the clamp frame (x tangent, y across, z down into the grip).
FINGER_SIZE_M = (0.018, 0.008, 0.030)
FINGER_TIP_BELOW_M = 0.008  # how far the fingertips reach below the DLO's centreline
HOUSING_SIZE_M = (0.045, 0.060, 0.050)
SAME_COLOUR_GAP_M = 0.04
FOREARM_RADIUS_M = 0.025
ARM_RADIUS_M = 0.042
#: How far from what it hides the arm link passes, on the line of sight to the camera.
ARM_CLEARANCE_M = 0.07


@dataclass(frozen=True)
class Prop:
    """One primitive to draw: a box (pose + size) or a tube (polyline + radius)."""

    key: str  # the ground-truth mask it belongs to
    material: Material
    box_pose: np.ndarray | None = None
    box_size_m: tuple[float, float, float] | None = None
    tube_base_m: np.ndarray | None = None
    radius_m: float = 0.0


def gripper_props(clamp_base: np.ndarray, dlo_radius_m: float, key: str) -> list[Prop]:
    """Two fingers either side of the DLO and the housing above them."""
    material = Material(GRIPPER_BGR)
    props = []
    z_finger = FINGER_TIP_BELOW_M - FINGER_SIZE_M[2] / 2.0
    y_finger = dlo_radius_m + FINGER_SIZE_M[1] / 2.0 + 0.001
    for side in (-1.0, 1.0):
        offset = clamp_base[:3, :3] @ np.array([0.0, side * y_finger, z_finger])
        props.append(Prop(key, material, pose(clamp_base[:3, :3], clamp_base[:3, 3] + offset), FINGER_SIZE_M))
    z_housing = FINGER_TIP_BELOW_M - FINGER_SIZE_M[2] - HOUSING_SIZE_M[2] / 2.0
    offset = clamp_base[:3, :3] @ np.array([0.0, 0.0, z_housing])
    props.append(Prop(key, material, pose(clamp_base[:3, :3], clamp_base[:3, 3] + offset), HOUSING_SIZE_M))
    return props


def occluder_fraction(occluder: Occluder, t_s: float) -> float | None:
    """Where along the DLO the occluder is at `t_s`, or None when it is absent."""
    if not occluder.start_s <= t_s <= occluder.end_s:
        return None
    span = occluder.end_s - occluder.start_s
    progress = 1.0 if span <= 0 else (t_s - occluder.start_s) / span
    return occluder.from_fraction + (occluder.to_fraction - occluder.from_fraction) * progress


def point_on(centreline: np.ndarray, fraction: float) -> tuple[np.ndarray, np.ndarray]:
    """Point and unit tangent at an arc-length fraction of a polyline."""
    seg = np.linalg.norm(np.diff(centreline, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.clip(fraction, 0.0, 1.0) * arc[-1]
    i = int(np.clip(np.searchsorted(arc, s) - 1, 0, len(seg) - 1))
    tangent = (centreline[i + 1] - centreline[i]) / max(seg[i], 1e-12)
    return centreline[i] + (s - arc[i]) * tangent, tangent


def _level_frame(tangent: np.ndarray) -> np.ndarray:
    """Rotation with x along the tangent's horizontal part and z up."""
    x = np.array([tangent[0], tangent[1], 0.0])
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.array([1.0, 0.0, 0.0])
    return np.column_stack([x, np.cross(UP, x), UP])


def _towards_camera(point: np.ndarray, camera_base_m: np.ndarray, distance_m: float) -> np.ndarray:
    """The point `distance_m` from `point` on its line of sight to the camera (never past
    the camera). A distance, not a height: for a camera looking from the side, as at the
    hanging U, a height above the DLO lies most of the way to the lens, and an arm link
    there filled the image."""
    ray = camera_base_m - point
    length = float(np.linalg.norm(ray))
    return point + ray * min(distance_m / max(length, 1e-9), 1.0)


def occluder_props(occluder: Occluder, key: str, fraction: float, centreline: np.ndarray,
                   clamps: tuple[np.ndarray, np.ndarray], dlo_radius_m: float,
                   dlo_material: Material, box_material: Material, camera_base_m: np.ndarray) -> list[Prop]:
    point, tangent = point_on(centreline, fraction)
    frame = _level_frame(tangent)
    size = occluder.size_m
    resting = point + UP * (dlo_radius_m + size[2] / 2.0)
    if occluder.kind == "hand":
        skin = Material(SKIN_BGR)
        operator_side = frame[:, 1] if frame[0, 1] > 0 else -frame[:, 1]  # towards +x
        wrist = resting + operator_side * (size[1] / 2 + FOREARM_RADIUS_M * 0.5) + UP * 0.2 * size[2]
        elbow = wrist + 0.30 * operator_side + 0.18 * UP
        return [Prop(key, skin, pose(frame, resting), size),
                Prop(key, skin, tube_base_m=np.array([wrist, elbow]), radius_m=FOREARM_RADIUS_M)]
    if occluder.kind == "box":
        return [Prop(key, box_material, pose(frame, resting), size)]
    if occluder.kind == "same_colour_above":
        return [Prop(key, dlo_material, pose(frame, resting + UP * SAME_COLOUR_GAP_M), size)]
    if occluder.kind == "same_colour_touching":
        return [Prop(key, dlo_material, pose(frame, resting), size)]
    clamp = clamps[0] if fraction < 0.5 else clamps[1]  # "arm": the nearer gripper's arm
    wrist = _towards_camera(clamp[:3, 3], camera_base_m, ARM_CLEARANCE_M + 0.03)  # above the housing
    elbow = _towards_camera(point, camera_base_m, ARM_CLEARANCE_M)
    shoulder_way = elbow + np.array([-0.20, 0.0, 0.15])  # back towards the robot's body
    return [Prop(key, Material(ARM_BGR),
                 tube_base_m=np.array([shoulder_way, elbow, wrist]), radius_m=ARM_RADIUS_M)]
