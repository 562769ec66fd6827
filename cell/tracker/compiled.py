"""The tracker's compiled kernels (Numba), made ready before the first frame.

Numba compiles a kernel at its first call, for the argument types of that call, and keeps
the machine code in its cache (`cache=True`: next to the module, or the user's cache
directory where that is read-only). Compiling all of them takes seconds on a first run,
loading them from the cache a few hundred milliseconds: either would land on a job's first
frame. `ready()` calls each once on a tiny input typed as the pipeline types it (the tests
check that tracking a frame afterwards compiles nothing new)."""

from __future__ import annotations

import threading

import numpy as np

from cell.tracker import camera_model, depth, em, prior
from cell.values import Extrinsics, Intrinsics

_lock = threading.Lock()
_ready = False


def kernels() -> tuple:
    """Every compiled kernel of the tracker (their `signatures` list what has been compiled)."""
    return depth._rects, depth._splat, em.em_steps, prior._squared_distances_to_polyline


def ready() -> None:
    """Compile (or load) every kernel for the types the pipeline calls it with; once per process."""
    global _ready
    with _lock:
        if _ready:
            return
        selected = np.full((2, 2), 255, np.uint8)
        filled = np.full((2, 2), 500, np.uint16)
        pinhole = Intrinsics(2, 2, 1.0, 1.0, 2.0, 2.0)
        k, inverse, modified = camera_model.align_model(pinhole, pinhole, Extrinsics(np.eye(3), np.zeros(3)))
        for bottom_right in (False, True):
            rects, values, _ = depth._rects(selected, filled, 0, 0, 400, np.float32(0.001), k, inverse, modified,
                                            bottom_right)
        depth._splat(np.zeros((2, 2), np.uint16), 0, 0, rects, values)
        points = np.zeros((3, 3))
        chain = np.linspace([0.0, 0.0, 0.4], [0.1, 0.0, 0.4], 8)
        fixed = np.eye(8)
        em.em_steps(points, chain, fixed, np.zeros((8, 3)), 1e-4, 1e-6, 1.0, 1.0, float("nan"), 1.08, 0.1, 1, 3e-4)
        prior.squared_distance_to_polyline(points, chain)
        _ready = True
