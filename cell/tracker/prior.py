"""What the last tracked frame says about this one (beyond the thesis, docs/tracker.md).

A `Prior` is the last tracked shape and where the grippers were then, camera frame.
The grippers hold the DLO's ends, so between two frames the shape is moved with them:
each point by the blend of the two grippers' displacements, weighted by its arc-length
fraction from the right gripper to the left one (`expected`). From the expected shape
come the adaptive depth band (`adaptive_band_m`) and the tube gate (`in_tube`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

#: A prior older than this gripper travel (m, either gripper) says nothing about the frame.
MAX_TRAVEL_M = 0.10


@dataclass(frozen=True)
class Prior:
    points_cam_m: np.ndarray  # (N, 3) the last tracked shape, right gripper end first
    grippers_cam_m: np.ndarray  # (2, 3) right and left grip points when it was tracked

    @staticmethod
    def of(points_cam_m: np.ndarray, right_cam_m: np.ndarray, left_cam_m: np.ndarray) -> "Prior":
        points = np.asarray(points_cam_m, float)
        grippers = np.array([right_cam_m, left_cam_m], float)
        if np.linalg.norm(points[-1] - grippers[0]) < np.linalg.norm(points[0] - grippers[0]):
            points = points[::-1]
        return Prior(points.copy(), grippers)

    def travel_m(self, right_cam_m: np.ndarray, left_cam_m: np.ndarray) -> float:
        """How far the farther-moved gripper went since the prior was tracked (m)."""
        return float(np.max(np.linalg.norm(np.array([right_cam_m, left_cam_m]) - self.grippers_cam_m, axis=1)))

    def expected(self, right_cam_m: np.ndarray, left_cam_m: np.ndarray) -> np.ndarray:
        """The last shape moved with the grippers to their positions now, (N, 3) camera frame."""
        seg = np.linalg.norm(np.diff(self.points_cam_m, axis=0), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        s = (arc / arc[-1] if arc[-1] > 0 else np.linspace(0.0, 1.0, len(arc)))[:, None]
        moved = np.array([right_cam_m, left_cam_m], float) - self.grippers_cam_m
        return self.points_cam_m + (1.0 - s) * moved[0] + s * moved[1]


def adaptive_band_m(expected_cam_m: np.ndarray | None, grippers_cam_m: np.ndarray, fixed_band_m: tuple[float, float],
                    margin_m: float) -> tuple[float, float]:
    """[near, far] camera depth (z, m) of the expected shape and the grippers, widened by the
    margin, and kept within the fixed band widened by the margin (the operator's bound: a DLO
    that dips towards the table does not bring the table in). Without an expected shape (a
    first frame), the fixed band widened to take in the grippers and the margin around them:
    a start pose may lie outside the fixed band."""
    z_grippers = np.asarray(grippers_cam_m, float).reshape(-1, 3)[:, 2]
    fixed_near, fixed_far = fixed_band_m
    if expected_cam_m is None:
        return min(fixed_near, float(z_grippers.min()) - margin_m), max(fixed_far, float(z_grippers.max()) + margin_m)
    z = np.concatenate([np.asarray(expected_cam_m, float)[:, 2], z_grippers])
    near = max(float(z.min()) - margin_m, fixed_near - margin_m, 1e-3)
    far = min(float(z.max()) + margin_m, fixed_far + margin_m)
    return (near, far) if near < far else (fixed_near, fixed_far)


def in_tube(points_cam_m: np.ndarray, curve_cam_m: np.ndarray, radius_m: float) -> np.ndarray:
    """Which points lie within `radius_m` of the polyline `curve_cam_m` (bool per point)."""
    return squared_distance_to_polyline(points_cam_m, curve_cam_m) <= radius_m * radius_m


def squared_distance_to_polyline(points_cam_m: np.ndarray, curve_cam_m: np.ndarray) -> np.ndarray:
    """Each point's squared distance (m^2) to the nearest point of the polyline `curve_cam_m`
    (a single point: the distance to it). Compiled: a frame asks it of a hundred voxel
    centres against a hundred segments, up to four times (NumPy's (points, segments, 3)
    temporaries took 0.2 ms of it)."""
    points = np.ascontiguousarray(points_cam_m, dtype=float).reshape(-1, 3)
    curve = np.ascontiguousarray(curve_cam_m, dtype=float).reshape(-1, 3)
    if len(points) == 0 or len(curve) == 0:
        return np.full(len(points), np.inf)
    return _squared_distances_to_polyline(points, curve)


@numba.njit(cache=True, error_model="numpy")
def _squared_distances_to_polyline(points, curve):
    """squared_distance_to_polyline's loops: per segment a + t (b - a), t clamped to [0, 1]."""
    segments = max(len(curve) - 1, 1)
    ab = np.zeros((segments, 3))
    length2 = np.full(segments, 1e-18)
    for j in range(len(curve) - 1):
        for d in range(3):
            ab[j, d] = curve[j + 1, d] - curve[j, d]
        length2[j] = max(ab[j, 0] * ab[j, 0] + ab[j, 1] * ab[j, 1] + ab[j, 2] * ab[j, 2], 1e-18)
    out = np.empty(len(points))
    for i in range(len(points)):
        best = np.inf
        for j in range(segments):
            apx, apy, apz = points[i, 0] - curve[j, 0], points[i, 1] - curve[j, 1], points[i, 2] - curve[j, 2]
            t = min(max((apx * ab[j, 0] + apy * ab[j, 1] + apz * ab[j, 2]) / length2[j], 0.0), 1.0)
            dx, dy, dz = apx - t * ab[j, 0], apy - t * ab[j, 1], apz - t * ab[j, 2]
            best = min(best, dx * dx + dy * dy + dz * dz)
        out[i] = best
    return out
