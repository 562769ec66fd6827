"""The tracker's compiled kernels (cell.tracker.compiled): ready before the first frame, and
the M-step's banded solver against LAPACK's dense one.

What the kernels compute is checked where their results are: align's mapping and z-buffer
against librealsense's own blocks (test_tracker_camera.py), the EM steps by the curve
model's tracking (test_tracker_curve.py), the distance to a polyline against NumPy's
formula (test_tracker_beyond.py).
"""

import numpy as np
import pytest

import tracker_scene as ts
from cell.tracker import Tracker, compiled
from cell.tracker.em import _solve_spd


def _signatures():
    return [list(kernel.signatures) for kernel in compiled.kernels()]


@pytest.mark.parametrize("shape_model", ["curve", "polynomial"])
def test_a_tracker_compiles_nothing_once_constructed(shape_model):
    """Every kernel is compiled for the types the pipeline calls it with before the first frame:
    tracking frames (a first one from the spanning tree, then warm starts, arms nearer than the
    band, the farther hole filling) adds no signature, so no frame waits for the compiler."""
    rig = ts.d435_rig(848, 480)
    params = ts.params_for("DLO7", (0.38, 0.49), preset="project", shape_model=shape_model)
    tracker = Tracker(params, rig.calibration)
    before = _signatures()
    assert all(before), "every kernel is compiled by the constructor"
    statuses = []
    for i in range(3):
        scene = ts.standard_scene("DLO7", seed=40 + i, right=(0.40, -0.22 + 0.01 * i, 0.12), left=(0.40, 0.22, 0.12))
        frame, reply = ts.render(rig, scene, i, robot_error_m=(0.0008, 0.0008, 0.0025))
        statuses.append(tracker.track(frame, reply).status)
    assert statuses == ["tracked"] * 3
    assert _signatures() == before


def _pentadiagonal(rng, k, spd=True):
    a = np.zeros((k, k))
    for offset, scale in ((0, 6.0), (1, -2.0), (2, 0.5)):
        values = scale * (1.0 + 0.1 * rng.random(k - offset))
        a += np.diag(values, offset) + (np.diag(values, -offset) if offset else 0.0)
    if not spd:
        a[k // 2, k // 2] = -3.0  # indefinite: the Cholesky factorisation breaks down there
    return a


@pytest.mark.parametrize("spd", [True, False], ids=["positive definite", "indefinite"])
def test_the_banded_solve_is_the_dense_one(spd):
    rng = np.random.default_rng(5)
    for k in (8, 40):
        a = _pentadiagonal(rng, k, spd)
        assert (np.linalg.eigvalsh(a) > 0).all() == spd
        b = rng.normal(size=(k, 2))
        assert np.allclose(_solve_spd(a, b), np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)


def test_a_singular_system_gives_nan_not_an_exception():
    """A singular M-step matrix (no grip point and no point assigned: bending and length alone do not
    fix the chain's position; here its extreme, all zeros) gets NaN from the solve, which the pipeline
    reports as a fit that is not finite, where a compiled division by zero would otherwise raise."""
    a = np.zeros((8, 8))
    assert np.isnan(_solve_spd(a, np.ones((8, 1)))).all()
