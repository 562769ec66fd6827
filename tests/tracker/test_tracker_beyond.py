"""The improvements beyond the thesis: the DLO's axis, the adaptive depth band, the tube gate.

Each is off in the thesis preset (TrackerParams(preset="thesis")) and switched on by one field;
the stateful ones make a Tracker's result depend on the frames it tracked before, and
only on those: the same frames in the same order give bit-identical shapes.
"""

import numpy as np
import pytest

import tracker_scene as ts
from cell.joblog.replay import compare_shapes
from cell.tracker import Tracker, TrackerError, TrackerParams
from cell.tracker.cloud import surface_to_axis
from cell.tracker.prior import Prior, adaptive_band_m, in_tube, squared_distance_to_polyline

OCCLUDER_M = (0.03, 0.02, 0.012)


def _scene(progress, occluded=False):
    return ts.along_quadratic_path(progress, occluded, occluder_m=OCCLUDER_M)


@pytest.fixture(scope="module")
def rig():
    return ts.d435_rig()


@pytest.fixture(scope="module")
def motion(rig):
    """Four frames along the path; the last two with a box of the DLO's colour resting on it."""
    scenes = [_scene(p, occluded=i >= 2) for i, p in enumerate((0.66, 0.69, 0.72, 0.75))]
    return scenes, [ts.render(rig, scene, i) for i, scene in enumerate(scenes)]


def test_the_thesis_preset_switches_every_option_off():
    p = TrackerParams(preset="thesis")
    assert (p.centreline, p.depth_band, p.gate) == ("surface", "fixed", "none") and not p.stateful
    thesis = dict(preset="thesis")
    assert TrackerParams(gate="tube", **thesis).stateful and TrackerParams(depth_band="adaptive", **thesis).stateful
    assert TrackerParams(shape_model="curve", **thesis).stateful
    assert not TrackerParams(centreline="axis", **thesis).stateful


@pytest.mark.parametrize("field,value", [("centreline", "middle"), ("depth_band", "auto"), ("gate", "box"),
                                         ("dlo_diameter_m", 0.0), ("band_margin_m", -0.01), ("gate_radius_m", 2.0)])
def test_bad_values_name_their_field(field, value):
    with pytest.raises(TrackerError, match=field):
        TrackerParams(**{field: value})


def test_surface_points_of_a_tube_move_to_its_axis():
    # a tube of radius 6 mm, axis along x at 0.45 m, seen from the origin: the visible surface
    # sampled uniformly across its width, as the pixels sample it
    r, z_axis = 0.006, 0.45
    u = np.linspace(-r, r, 2001)[1:-1]
    surface = np.stack([np.zeros_like(u), u, z_axis - np.sqrt(r * r - u * u)], axis=1)
    assert surface[:, 2].mean() == pytest.approx(z_axis - np.pi / 4 * r, abs=2e-5)
    moved = surface_to_axis(surface, r)
    assert moved.mean(axis=0) == pytest.approx([0.0, 0.0, z_axis], abs=5e-5)
    assert surface_to_axis(np.zeros((0, 3)), r).shape == (0, 3)


def test_the_axis_centreline_removes_the_depth_bias(rig):
    _, scene, frame, reply = ts.cached(dlo_name="DLO1")
    axis = ts.truth_cam_m(rig, scene, visible_surface=False)
    errors = {}
    for centreline in ("surface", "axis"):
        params = ts.params_for("DLO1", centreline=centreline, dlo_diameter_m=0.012)
        shape = Tracker(params, rig.calibration).track(frame, reply)
        errors[centreline] = ts.distance_to_polyline(shape.points_cam_m, axis).mean()
    # the surface lies pi/4 x 6 mm = 4.7 mm in front of the axis
    assert errors["surface"] > 3e-3 and errors["axis"] < 1.5e-3


def test_the_expected_shape_moves_with_the_grippers():
    line = np.stack([np.linspace(-0.2, 0.2, 5), np.zeros(5), np.full(5, 0.45)], axis=1)
    prior = Prior.of(line[::-1], line[0], line[-1])  # given left to right: reordered right first
    assert np.array_equal(prior.points_cam_m, line)
    shift = np.array([0.0, 0.01, 0.0])
    assert np.allclose(prior.expected(line[0] + shift, line[-1] + shift), line + shift)
    moved = prior.expected(line[0], line[-1] + 2 * shift)  # only the left gripper moved
    assert np.allclose(moved[:, 1], [0.0, 0.005, 0.01, 0.015, 0.02])
    assert prior.travel_m(line[0], line[-1] + 2 * shift) == pytest.approx(0.02)


def test_the_tube_is_the_distance_to_the_polyline():
    rng = np.random.default_rng(3)
    curve = np.stack([np.linspace(-0.2, 0.2, 40), 0.03 * np.sin(np.linspace(0, 3, 40)), np.full(40, 0.45)], 1)
    points = curve[rng.integers(0, 40, 300)] + rng.normal(0, 0.02, (300, 3))
    dense = np.concatenate([a + np.linspace(0, 1, 400)[:, None] * (b - a) for a, b in zip(curve[:-1], curve[1:])])
    nearest = np.min(np.linalg.norm(points[:, None] - dense[None], axis=2), axis=1)
    clear = np.abs(nearest - 0.015) > 1e-4  # away from the boundary, where the dense sampling decides
    assert np.array_equal(in_tube(points, curve, 0.015)[clear], (nearest <= 0.015)[clear])
    assert in_tube(np.zeros((0, 3)), curve, 0.015).shape == (0,)


@pytest.mark.parametrize("offset_m", [0.0, 30.0])
def test_the_polyline_distance_is_the_projection_clamped_to_each_segment(offset_m):
    """The compiled distances against NumPy's (points, segments, 3) formula, on random walks near
    the origin and 30 m from it (where the squared coordinates dwarf the distances), and a curve
    of one point: the distance to it."""
    rng = np.random.default_rng(8)
    for _ in range(50):
        curve = np.cumsum(rng.normal(0, 0.01, (60, 3)), axis=0) + [offset_m, 0.0, 0.45]
        points = curve[rng.integers(0, 60, 120)] + rng.normal(0, 0.015, (120, 3))
        ap = points[:, None, :] - curve[None, :-1, :]
        ab = np.diff(curve, axis=0)
        t = np.clip(np.einsum("psk,sk->ps", ap, ab) / np.einsum("sk,sk->s", ab, ab), 0.0, 1.0)
        d = ap - t[:, :, None] * ab[None]
        expected = np.einsum("psk,psk->ps", d, d).min(axis=1)
        assert np.allclose(squared_distance_to_polyline(points, curve), expected, rtol=1e-9, atol=1e-15)
    point = np.array([[offset_m, 0.0, 0.45]])
    assert np.allclose(squared_distance_to_polyline(point + [0.0, 0.03, 0.04], point), [0.05 ** 2])


def test_the_adaptive_band():
    grippers = np.array([[-0.2, 0.0, 0.44], [0.2, 0.0, 0.46]])
    # a first frame: the fixed band, widened to take in the grippers and the margin
    assert adaptive_band_m(None, grippers, (0.40, 0.45), 0.03) == pytest.approx((0.40, 0.49))
    expected = np.array([[0.0, 0.0, 0.41], [0.1, 0.0, 0.43]])
    assert adaptive_band_m(expected, grippers, (0.40, 0.45), 0.03) == pytest.approx((0.38, 0.48))
    # never beyond the fixed band widened by the margin: a DLO dipping to the table leaves the table out
    dipping = np.array([[0.0, 0.0, 0.41], [0.1, 0.0, 0.70]])
    assert adaptive_band_m(dipping, grippers, (0.40, 0.50), 0.03) == pytest.approx((0.38, 0.53))


def test_the_tube_gate_rejects_a_same_colour_occluder_after_a_clear_frame(rig, motion):
    scenes, frames = motion
    params = ts.params_for("DLO7")
    gated = Tracker(params.replace(gate="tube"), rig.calibration)
    plain = Tracker(params, rig.calibration)
    for scene, (frame, reply) in zip(scenes, frames):
        truth = ts.truth_cam_m(rig, scene)
        with_gate, without = gated.track(frame, reply), plain.track(frame, reply)
    error_gate = ts.distance_to_polyline(with_gate.points_cam_m, truth).mean()
    error_plain = ts.distance_to_polyline(without.points_cam_m, truth).mean()
    assert error_plain > 5e-3, "the occluder should corrupt the fit without the gate"
    assert error_gate < 2e-3
    assert with_gate.counts["gated_pts"] < with_gate.counts["downsampled_pts"]
    assert "tube around the last shape" in with_gate.message and without.counts["gated_pts"] == -1


def test_stateful_tracking_is_reproducible_frame_by_frame(rig, motion):
    _, frames = motion
    params = ts.params_for("DLO7").replace(gate="tube", depth_band="adaptive", centreline="axis")
    first, second = Tracker(params, rig.calibration), Tracker(params, rig.calibration)
    for frame, reply in frames:
        first.fit_input(frame, reply)  # looking at a frame's points does not change the state
        a, b = first.track(frame, reply), second.track(frame, reply)
        assert compare_shapes(a, b) == ((), 0.0)
    # the state is the last tracked shape: a fresh (or reset) tracker sees a first frame
    second.reset()
    fresh = Tracker(params, rig.calibration).track(*frames[-1])
    assert compare_shapes(second.track(*frames[-1]), fresh) == ((), 0.0)
    assert compare_shapes(first.track(*frames[-1]), fresh)[0], "the last shape should change the result"
