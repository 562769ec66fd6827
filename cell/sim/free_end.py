"""The part of the DLO past the right gripper: it leaves the clamp along the
rod's outward tangent, bends down under its weight and, if long enough, lies on
the table (thesis figure 4.14).

A kinematic model, not a second rod solve: a short, stiff end is a small-
deflection cantilever; a longer or softer one hangs along a cubic curve that
touches down tangentially at a reach set by the DLO's gravity length, then lies
straight on the table. Base frame, metres.
"""

from __future__ import annotations

import numpy as np

from cell.dlos import Dlo
from cell.job import TABLE_Z_BASE_M

SAMPLE_SPACING_M = 0.01
#: a cantilever deflecting more than this fraction of its length is no longer "small deflection"
_CANTILEVER_LIMIT = 0.3


def free_end_base(dlo: Dlo, free_length_m: float, right_clamp_base: np.ndarray) -> np.ndarray:
    """(M, 3) points from the right clamp outward along the free end; (0, 3) if none."""
    if free_length_m <= 1e-6:
        return np.zeros((0, 3))
    start = right_clamp_base[:3, 3].astype(np.float64)
    outward = -right_clamp_base[:3, 0] / np.linalg.norm(right_clamp_base[:3, 0])
    rest_z = TABLE_Z_BASE_M + dlo.diameter_m / 2.0
    drop_m = start[2] - rest_z
    s = np.linspace(0.0, free_length_m, max(2, int(np.ceil(free_length_m / SAMPLE_SPACING_M)) + 1))
    deflection = dlo.weight_n_m * s**2 * (6 * free_length_m**2 - 4 * free_length_m * s + s**2) / (
        24.0 * dlo.bending_stiffness_nm2)
    cantilever = start + s[:, None] * outward - deflection[:, None] * np.array([0.0, 0.0, 1.0])
    if deflection[-1] < _CANTILEVER_LIMIT * free_length_m and cantilever[:, 2].min() > rest_z:
        return cantilever
    return _hang_and_lie(start, outward, drop_m, rest_z, free_length_m, dlo.bending_length_m)


def _hang_and_lie(start, outward, drop_m, rest_z, free_length_m, gravity_length) -> np.ndarray:
    horizontal = np.array([outward[0], outward[1], 0.0])
    if np.linalg.norm(horizontal) < 1e-6:
        horizontal = np.array([1.0, 0.0, 0.0])
    horizontal /= np.linalg.norm(horizontal)
    reach = float(np.clip(1.5 * gravity_length, 0.4 * drop_m, 2.5 * drop_m))
    touchdown = start + reach * horizontal
    touchdown[2] = rest_z
    handle = 0.5 * reach
    control = np.array([start, start + handle * outward, touchdown - handle * horizontal, touchdown])
    u = np.linspace(0.0, 1.0, 200)[:, None]
    hang = ((1 - u) ** 3 * control[0] + 3 * (1 - u) ** 2 * u * control[1]
            + 3 * (1 - u) * u**2 * control[2] + u**3 * control[3])
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(hang, axis=0), axis=1))])
    lying = max(0.0, free_length_m - arc[-1])
    if lying > 0:  # straight on the table past the touchdown
        tail = np.linspace(0.0, lying, max(2, int(np.ceil(lying / SAMPLE_SPACING_M)) + 1))[1:]
        hang = np.vstack([hang, touchdown + tail[:, None] * horizontal])
        arc = np.concatenate([arc, arc[-1] + tail])
    samples = np.linspace(0.0, min(free_length_m, arc[-1]),
                          max(2, int(np.ceil(free_length_m / SAMPLE_SPACING_M)) + 1))
    return np.column_stack([np.interp(samples, arc, hang[:, k]) for k in range(3)])
