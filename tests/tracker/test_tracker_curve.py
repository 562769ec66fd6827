"""The curve model (`shape_model: curve`) on shapes no polynomial along the grip line can draw.

Synthetic frames of tracker_scene (DLO7, the D435i-like rig, the gripper fingers, the free
end past the right gripper, a same-kind DLO on the table, the robot's reported grip points
off by 0.8/0.8/2.5 mm): a planar loop seen from above (grippers 5 cm apart round a 6 cm
circle), a full-period S whose bends (3.3 cm radius) reach 2 cm past the grip points, a U hanging 9 cm below
grippers 6 cm apart (seen from the front at 45 degrees: from above it is edge-on). The
wrists stand above the loop and the S in a real cell and hide most of them from a camera
above; they are left out here (`arms=False`) so that what is measured is the model, not
the view. Errors are to the true axis (the project preset moves the cloud onto it).
"""

import dataclasses

import numpy as np
import pytest

import tracker_scene as ts
from cell.tracker import Tracker
from cell.tracker.curve import median, order_by_tree, register, resample
from cell.tracker.pipeline import GATE_KEPT_RATIO

ERROR = (0.0008, 0.0008, 0.0025)  # the robot's grip-point error, m (1 sigma, base frame)
SHAPES = {
    "loop": (dict(kind="loop", right=(0.40, -0.025, 0.12), left=(0.40, 0.025, 0.12), radius_m=0.03), None),
    "s": (dict(kind="s", right=(0.40, -0.14, 0.12), left=(0.40, 0.14, 0.12), bow_m=0.06, overhang_m=0.02), None),
    "u": (dict(kind="u", right=(0.40, -0.03, 0.15), left=(0.40, 0.03, 0.15), radius_m=0.05),
          ((0.05, 0.0, 0.40), (0.40, 0.0, 0.10), (0.0, 1.0, 0.0))),
}


def curve_params(band_m=(0.25, 0.52), **kw):
    return ts.params_for("DLO7", band_m, **{"preset": "project", "shape_model": "curve", **kw})


def sequence(name, frames=4, step_m=(0.003, 0.002, 0.0), **scene_kw):
    """Frames of one shape while both grippers move together by `step_m` per frame."""
    axis_kw, camera = SHAPES[name]
    axis_kw = dict(axis_kw)
    kind = axis_kw.pop("kind")
    rig = ts.d435_rig(cam_to_base=None if camera is None else ts.look_at(*camera))
    out = []
    for i in range(frames):
        shift = np.multiply(step_m, i)
        kw = dict(axis_kw, right=tuple(np.add(axis_kw["right"], shift)), left=tuple(np.add(axis_kw["left"], shift)))
        scene = ts.standard_scene("DLO7", kind, seed=3 + i, arms=False, **kw, **scene_kw)
        frame, reply = ts.render(rig, scene, i, robot_error_m=ERROR)
        out.append((frame, reply, ts.truth_cam_m(rig, scene, visible_surface=False), scene))
    return rig, out


def errors_mm(shape, truth):
    return ts.distance_to_polyline(shape.points_cam_m, truth) * 1e3


@pytest.fixture(scope="module", params=sorted(SHAPES))
def shape_run(request):
    return request.param, sequence(request.param)


def test_the_shape_is_beyond_a_polynomial_and_within_3_mm_for_the_curve(shape_run):
    name, (rig, frames) = shape_run
    true_length = np.linalg.norm(np.diff(frames[0][2], axis=0), axis=1).sum()
    curve = Tracker(curve_params(held_length_m=true_length), rig.calibration)  # a job gives it
    polynomial = Tracker(curve_params(shape_model="polynomial"), rig.calibration)
    for i, (frame, reply, truth, _) in enumerate(frames):
        shape = curve.track(frame, reply)
        assert shape.status == "tracked", shape.message
        assert ("spanning tree" if i == 0 else "last shape") in shape.message, shape.message
        e = errors_mm(shape, truth)
        assert e.mean() < 3.0 and e.max() < 10.0, (name, i, e.mean(), e.max())
        # the curve runs the whole way: no true point is far from it
        assert ts.distance_to_polyline(truth, shape.points_cam_m).max() * 1e3 < 10.0
        assert np.linalg.norm(shape.points_cam_m[0] - truth[0]) < 0.01  # right gripper first
        assert shape.coeffs_y.size == 0 and np.array_equal(shape.fit_to_cam, np.eye(4))
        # held near the held length (a tight loop: within 8 %; the ends bend less than it does)
        assert abs(shape.length_m - true_length) < 0.08 * true_length and shape.held_length_m == true_length
        assert 0 <= shape.unseen_m < 0.05
        poly = polynomial.track(frame, reply)
        assert errors_mm(poly, truth).max() > 10.0  # what the thesis's model cannot follow


def test_the_spanning_tree_orders_the_voxels_and_leaves_the_branches_off():
    rng = np.random.default_rng(4)
    truth = ts.dlo_axis("loop", right=(0.0, -0.025, 0.4), left=(0.0, 0.025, 0.4), radius_m=0.03, n=200)
    on = truth[rng.choice(len(truth), 14, replace=False)] + rng.normal(0, 0.001, (14, 3))
    branch = truth[0] + np.linspace(0.02, 0.07, 6)[:, None] * np.array([0.7, -0.7, 0.0])  # a free end
    cloud = rng.permutation(np.vstack([on, branch]))
    path = order_by_tree(cloud, truth[0], truth[-1])
    assert np.array_equal(path[0], truth[0]) and np.array_equal(path[-1], truth[-1])
    inner = path[1:-1]
    assert len(inner) == 14 and ts.distance_to_polyline(inner, truth).max() < 0.003
    # in the order of the arc from the right grip point to the left one
    arc = [np.argmin(np.linalg.norm(truth - p, axis=1)) for p in inner]
    assert arc == sorted(arc)


def test_a_missing_grip_point_ends_the_chain_at_the_trees_far_end():
    line = np.stack([np.linspace(-0.1, 0.1, 21), np.zeros(21), np.full(21, 0.4)], axis=1)
    path = order_by_tree(line[1:-1], None, line[-1])
    assert np.allclose(path[0], line[1]) and np.allclose(path[-1], line[-1])


def test_length_and_smoothness_bridge_a_hidden_stretch():
    """A U of points with its middle third missing, from the last shape (the true one): the
    held length keeps the hidden bottom where it was; without it, bending draws it in."""
    truth = ts.dlo_axis("u", right=(0.0, -0.03, 0.4), left=(0.0, 0.03, 0.4), radius_m=0.05, n=400)
    s = np.linspace(0, 1, len(truth))
    seen = truth[(s < 0.33) | (s > 0.67)][::4]
    length = np.linalg.norm(np.diff(truth, axis=0), axis=1).sum()
    start = resample(truth, 40)
    params = curve_params()
    held, _ = register(seen, start, truth[0], truth[-1], params, length, 60)
    free, _ = register(seen, start, truth[0], truth[-1], params, None, 60)
    bottom = truth[len(truth) // 2]
    reach = {name: np.linalg.norm(chain - bottom, axis=1).min() for name, chain in (("held", held), ("free", free))}
    assert reach["held"] < 0.006 and reach["free"] > reach["held"] + 0.003, reach
    assert ts.distance_to_polyline(held, truth).max() < 0.005


def test_a_tight_loop_under_a_hand_keeps_its_held_length(monkeypatch):
    """A 6 cm loop between grip points 5 cm apart, a quarter of it hidden (a hand), tracked
    frame after frame from its last shape: bending pulls a chain this curved shorter than the
    length term holds it, so the rest length grows (up to REST_GAIN_MAX) until the chain comes
    nearer its held length; with the rest length fixed it stays short and cuts across the
    hidden stretch."""
    import cell.tracker.curve as curve

    truth = ts.dlo_axis("loop", right=(0.0, -0.025, 0.44), left=(0.0, 0.025, 0.44), radius_m=0.032, n=400)
    held = curve.arc_length_m(truth)
    s = np.linspace(0.0, 1.0, len(truth))
    rng = np.random.default_rng(3)
    seen = truth[(s < 0.55) | (s > 0.8)][::5]
    seen = seen + rng.normal(0.0, 1.0, seen.shape) * [0.0007, 0.0007, 0.002]
    out = {}
    for gain in (curve.REST_GAIN_MAX, 1.0):
        monkeypatch.setattr(curve, "REST_GAIN_MAX", gain)
        chain = resample(truth, 40)
        for _ in range(8):
            chain, _ = register(seen, chain, truth[0], truth[-1], curve_params(), held, curve.WARM_STEPS)
        out[gain] = (curve.arc_length_m(chain), ts.distance_to_polyline(truth, chain).max())
    (grown, worst), (fixed, worst_fixed) = out.values()
    assert grown > 0.965 * held and fixed < grown - 0.002, (held, out)
    assert worst < 0.0025 and worst_fixed > worst + 0.0003, out


def _turned(direction, degrees, seed):
    """`direction` turned by `degrees` about an axis across it, of random bearing."""
    rng = np.random.default_rng(seed)
    across = np.cross(direction, rng.normal(size=3))
    across /= np.linalg.norm(across)
    angle = np.radians(degrees)
    return np.cos(angle) * direction + np.sin(angle) * across


def _end_directions(truth):
    return [(truth[1] - truth[0]) / np.linalg.norm(truth[1] - truth[0]),
            (truth[-1] - truth[-2]) / np.linalg.norm(truth[-1] - truth[-2])]


def _held_rod(angle_deg: float) -> np.ndarray:
    """DLO7's shape by the rod model (cell/sim/rod.py), 40 cm of it held by clamps 30 cm apart
    whose axes both lean `angle_deg` out of the grip line, in the plane across the camera's view."""
    from cell.dlos import CATALOGUE
    from cell.sim.rod import solve_rod

    clamps = []
    for y, side in ((-0.15, 1.0), (0.15, -1.0)):
        x = np.array([side * np.sin(np.radians(angle_deg)), np.cos(np.radians(angle_deg)), 0.0])
        pose = np.eye(4)
        pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0], (0, y, 0.45)
        clamps.append(pose)
    return resample(solve_rod(CATALOGUE["DLO7"], 0.40, *clamps).centreline_base_m, 400)


def test_a_hidden_end_leaves_its_grip_along_the_grippers_direction():
    """The grippers turn from 40 to 60 degrees out of the grip line while an arm hides the
    right 30 % of the DLO (the rod model's shapes, tracked from the last one): without the
    grippers' directions the chain leaves the right grip point as straight as bending lets it
    (a spline's natural end) and cuts under the arch the DLO makes out of the grip; with them,
    3 degrees off as a grasp is, it follows the arch."""
    truth, before = _held_rod(60.0), _held_rod(40.0)
    s = np.linspace(0.0, 1.0, len(truth))
    rng = np.random.default_rng(4)
    seen = truth[s > 0.3][::5]
    seen = seen + rng.normal(0.0, 1.0, seen.shape) * [0.0007, 0.0007, 0.002]
    length = np.linalg.norm(np.diff(truth, axis=0), axis=1).sum()
    tangents = [_turned(t, 3.0, seed) for seed, t in enumerate(_end_directions(truth))]
    worst = {}
    for name, given in (("directions", tangents), ("none", (None, None))):
        chain = resample(before, 40)
        for _ in range(5):
            chain, _ = register(seen, chain, truth[0], truth[-1], curve_params(), length, 10, tangents_cam=given)
        worst[name] = ts.distance_to_polyline(truth[s < 0.3], chain).max()
    assert worst["directions"] < 0.002 and worst["none"] > worst["directions"] + 0.003, worst


def test_a_seen_end_follows_its_points_not_a_wrong_direction():
    """Where the cloud covers an end, the clamp term fades (CLAMP_REACH_M): a direction 25
    degrees off, as a DLO slipped in the fingers would give, leaves the seen chain where its
    points are."""
    truth = ts.dlo_axis("quadratic", right=(0.0, -0.2, 0.45), left=(0.0, 0.2, 0.45), bow_m=0.06, sag_m=0.0, n=400)
    rng = np.random.default_rng(6)
    seen = truth[::5] + rng.normal(0.0, 1.0, truth[::5].shape) * [0.0007, 0.0007, 0.002]
    length = np.linalg.norm(np.diff(truth, axis=0), axis=1).sum()
    start = resample(truth, 40)
    wrong = [_turned(t, 25.0, seed) for seed, t in enumerate(_end_directions(truth))]
    chains = {name: register(seen, start, truth[0], truth[-1], curve_params(), length, 30, tangents_cam=given)[0]
              for name, given in (("wrong", wrong), ("none", (None, None)))}
    assert np.abs(chains["wrong"] - chains["none"]).max() < 0.0005
    assert ts.distance_to_polyline(chains["wrong"], truth).max() < 0.0025


def test_the_reply_directions_reach_the_chain_in_the_camera_frame():
    """The tracker turns the reply's directions (base frame) into the camera's and refuses what
    is not a direction: a zero or non-finite vector counts as none."""
    from cell.tracker.pipeline import _gripper_tangents_cam

    base_to_cam = np.eye(4)
    base_to_cam[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    reply = dataclasses.replace(ts.render(ts.d435_rig(), ts.standard_scene(), 0)[1],
                                right_tangent_base=np.array([2.0, 0.0, 0.0]),
                                left_tangent_base=np.array([np.nan, 1.0, 0.0]))
    right, left = _gripper_tangents_cam(reply, base_to_cam)
    assert np.allclose(right, [0.0, 1.0, 0.0]) and left is None
    zero = dataclasses.replace(reply, right_tangent_base=np.zeros(3), left_tangent_base="up")
    assert _gripper_tangents_cam(zero, base_to_cam) == (None, None)


def test_a_hidden_stretch_hangs_under_gravity_from_the_spanning_tree(monkeypatch):
    """A DLO sagging 4 cm over a 50 cm span (a tilted camera: gravity is not its z), its
    middle 35 % unseen (a translucent hose's depth holes), from the spanning tree's start,
    straight across the hole: with gravity the held length hangs down where the DLO does;
    without it the chain bulges no way in particular. The depth weighs as much as x and y
    here: with the default tenth the seen ends beside a hole this long give way along the
    camera's z and the stretch hangs 6 mm too deep (docs/tracker.md, known limits)."""
    import cell.tracker.curve as curve

    monkeypatch.setattr(curve, "DEPTH_WEIGHT", 1.0)
    down = np.array([0.0, 0.6, 0.8])
    u = np.linspace(-1.0, 1.0, 400)
    truth = np.array([0.0, 0.0, 0.45]) + 0.25 * u[:, None] * [1.0, 0.0, 0.0] + 0.04 * (1 - u ** 2)[:, None] * down
    rng = np.random.default_rng(5)
    seen = truth[np.abs(u) > 0.35][::6]
    seen = seen + rng.normal(0.0, 0.001, seen.shape)
    length = np.linalg.norm(np.diff(truth, axis=0), axis=1).sum()
    start = resample(order_by_tree(seen, truth[0], truth[-1]), 40)
    worst = {}
    for name, gravity in (("gravity", down), ("none", None)):
        chain, _ = register(seen, start, truth[0], truth[-1], curve_params(), length, 30, gravity)
        worst[name] = ts.distance_to_polyline(truth, chain).max()
    assert worst["gravity"] < 0.0025 and worst["none"] > worst["gravity"] + 0.0015, worst


def still_s(frames):
    """Frames of the S standing still and its true length: (rig, frames, length)."""
    rig, frames = sequence("s", frames=frames, step_m=(0.0, 0.0, 0.0))
    return rig, frames, float(np.linalg.norm(np.diff(frames[0][2], axis=0), axis=1).sum())


def tracked_first_two(rig, frames, length, **params):
    """A tracker given the S's true length (and `params`) that has tracked its first two frames."""
    tracker = Tracker(curve_params(held_length_m=length, **params), rig.calibration)
    for frame, reply, _, _ in frames[:2]:
        assert tracker.track(frame, reply).status == "tracked"
    return tracker


def still_s_tracked(frames, **params):
    """Frames of the S standing still, a tracker given its true length (and `params`) and the
    first two tracked: (rig, frames, tracker, length)."""
    rig, frames, length = still_s(frames)
    return rig, frames, tracked_first_two(rig, frames, length, **params), length


def test_a_hand_over_the_dlo_is_bridged_and_reported_unseen():
    """The S tracked, then a hand (a box not of the DLO's colour) covers 5 cm of it; the
    job's held length (the true one here) and the last shape carry the curve across."""
    rig, frames, tracker, length = still_s_tracked(3)
    _, _, truth, scene = frames[2]
    middle = scene.dlo.axis_base_m[len(scene.dlo.axis_base_m) // 2]
    hand = ts.Box((middle[0], middle[1], middle[2] + 0.03), (0.035, 0.025, 0.012), (150, 170, 200))
    covered = dataclasses.replace(scene, others=scene.others + (hand,), seed=40)
    frame, reply = ts.render(rig, covered, 3, robot_error_m=ERROR)
    shape = tracker.track(frame, reply)
    assert shape.status == "tracked", shape.message
    e = errors_mm(shape, truth)
    assert e.mean() < 3.0 and e.max() < 10.0, (e.mean(), e.max())
    assert 0.04 < shape.unseen_m < 0.12, shape.unseen_m  # the hand's 7 cm, seen from above
    assert abs(shape.length_m - length) < 0.05 * length and shape.held_length_m == length


def test_a_lost_track_recovers_from_the_spanning_tree():
    rig, frames = sequence("loop", frames=1)
    tracker = Tracker(curve_params(), rig.calibration)
    frame, reply, truth, scene = frames[0]
    first = tracker.track(frame, reply)
    assert first.status == "tracked"
    # nothing of the DLO in view (lifted out of it): the last shape moved with the grippers
    lifted = dataclasses.replace(scene, dlo=dataclasses.replace(scene.dlo, axis_base_m=scene.dlo.axis_base_m + [0, 0, 2]))
    frame_empty, _ = ts.render(rig, lifted, 1)
    kept = tracker.track(frame_empty, reply)
    assert kept.status == "degraded" and "last shape" in kept.message, kept.message
    assert np.abs(kept.points_cam_m - first.points_cam_m).max() < 5e-4  # the grippers did not move
    # the grippers then far from where it was (12 cm): the last shape says nothing, the tree does
    axis_kw = dict(SHAPES["loop"][0])
    axis_kw.pop("kind")
    shift = np.array([0.0, 0.12, 0.0])
    there = ts.standard_scene("DLO7", "loop", seed=9, arms=False, right=tuple(np.add(axis_kw.pop("right"), shift)),
                              left=tuple(np.add(axis_kw.pop("left"), shift)), **axis_kw)
    frame, reply = ts.render(rig, there, 2, robot_error_m=ERROR)
    shape = tracker.track(frame, reply)
    assert shape.status == "tracked" and "spanning tree" in shape.message, shape.message
    e = errors_mm(shape, ts.truth_cam_m(rig, there, visible_surface=False))
    assert e.mean() < 3.0 and e.max() < 10.0, (e.mean(), e.max())


def test_the_curve_is_the_default_and_the_polynomial_stays_selectable():
    from cell.tracker import TrackerParams

    assert TrackerParams().shape_model == "curve" and TrackerParams().stateful
    assert TrackerParams(shape_model="polynomial").shape_model == "polynomial"
    assert TrackerParams(preset="thesis").shape_model == "polynomial"
    assert ts.params_for("DLO7").shape_model == "polynomial"  # the thesis's set


def with_box(frames, i, lift_m):
    """Frame `i` of `frames` with a 6 x 4 x 3 cm box of the DLO's colour centred `lift_m` above its middle."""
    _, _, truth, scene = frames[i]
    middle = scene.dlo.axis_base_m[len(scene.dlo.axis_base_m) // 2]
    box = ts.Box((middle[0], middle[1], middle[2] + lift_m), (0.03, 0.02, 0.015), scene.dlo.color_bgr)
    return dataclasses.replace(scene, others=scene.others + (box,)), truth


def test_a_box_of_its_colour_above_it_does_not_draw_a_fresh_chain():
    """The S tracked clear, then a 6 x 4 x 3 cm box of the DLO's colour 4 cm above its middle,
    kept in the mask (`blobs: keep`, as the thesis does): the tube gate leaves the box's voxels
    out (less than 70 % kept), so a fresh chain through the whole cloud is tried; it goes by
    the box and explains the tube's own points worse, so the warm chain is kept and stays on
    the DLO."""
    rig, frames, tracker, _ = still_s_tracked(4, blobs="keep")
    for i in (2, 3):
        scene, truth = with_box(frames, i, 0.04)
        frame, reply = ts.render(rig, scene, i, robot_error_m=ERROR)
        shape = tracker.track(frame, reply)
        assert shape.counts["gated_pts"] < GATE_KEPT_RATIO * shape.counts["downsampled_pts"], shape.counts
        assert "whole cloud" not in shape.message, shape.message
        e = errors_mm(shape, truth)
        assert e.mean() < 3.0 and e.max() < 10.0, (e.mean(), e.max())


@pytest.mark.parametrize("lift_m", [0.04, 0.018])
def test_a_box_of_its_colour_on_or_above_it_is_left_out_of_the_mask(lift_m):
    """The same box 4 cm above the S, and resting on it (its 3 cm height centred 1.8 cm above the
    axis, the DLO 6 mm thick): wider than any stretch of the DLO, its pixels are left out of
    the contour mask (the default, `blobs: remove`), so nothing of it reaches the cloud: the
    tube keeps nearly every voxel and the curve stays on the DLO, within 3 mm mean and 10 mm max.
    Kept in the mask (`blobs: keep`), the box's top (about 80 x 55 px) is in the cloud."""
    rig, frames, length = still_s(3)
    tracker, kept_tracker = (tracked_first_two(rig, frames, length, blobs=blobs) for blobs in ("remove", "keep"))
    scene, truth = with_box(frames, 2, lift_m)
    frame, reply = ts.render(rig, scene, 2, robot_error_m=ERROR)
    shape = tracker.track(frame, reply)
    assert "of the DLO's colour wider than 25 mm left out" in shape.message, shape.message
    assert shape.counts["gated_pts"] >= 0.9 * shape.counts["downsampled_pts"], shape.counts
    e = errors_mm(shape, truth)
    assert e.mean() < 3.0 and e.max() < 10.0, (e.mean(), e.max())
    kept = kept_tracker.track(frame, reply)
    assert "left out" not in kept.message
    assert kept.counts["cloud_pts"] > shape.counts["cloud_pts"] + 2000, (kept.counts, shape.counts)


@pytest.mark.parametrize("cut", ["top out of the band", "depth seen through"])
def test_a_box_of_its_colour_the_band_cuts_is_measured_whole(cut):
    """The box resting on the S, cut by the depth band: its top nearer than the band's near
    limit (a band 2 cm nearer than the DLO's top, so only the box's sides are in it), or a box
    whose depth the camera sees through (the DLO and the table behind it, as through a
    translucent hose's material). What of the box stays in the band (its edges: 180 and 770 px
    of the cloud here) is narrower than a blob, so the band's mask alone shows none. Measured
    on the colour mask of every pixel, the box is whole, wider than a blob: its pixels in the
    band are left out, and the curve stays on the DLO, within 3 mm mean and 10 mm max."""
    from cell.tracker.blobs import blob_mask
    from cell.tracker.depth import band_image
    from cell.tracker.roi import halved
    from cell.tracker.segment import segment

    rig, frames, length = still_s(3)
    truth_z_m = frames[0][2][:, 2]
    band_m = (float(truth_z_m.min()) - 0.02, 0.52) if cut == "top out of the band" else (0.25, 0.52)
    tracker = tracked_first_two(rig, frames, length, band_m=band_m)
    scene, truth = with_box(frames, 2, 0.018)
    frame, reply = ts.render(rig, scene, 2, robot_error_m=ERROR)
    if cut == "depth seen through":
        behind, _ = ts.render(rig, dataclasses.replace(scene, others=scene.others[:-1]), 2, robot_error_m=ERROR)
        frame = dataclasses.replace(frame, depth_z16=behind.depth_z16)
    p = tracker.params
    band_raw = p.band_raw(frame.depth_scale_m)
    band = band_image(frame, band_raw)
    seg = segment(frame.color_bgr, band, p)
    assert seg.contour_px > 0
    nothing_else = np.zeros_like(halved(seg.contour_mask))
    assert blob_mask(seg.contour_mask, nothing_else, seg.roi, band, band_raw[0], frame.color_intrinsics.fx,
                     frame.depth_scale_m, p.dlo_diameter_m, p.closing_kernel_px) is None  # the band's mask alone

    kept = tracked_first_two(rig, frames, length, band_m=band_m, blobs="keep").track(frame, reply)
    shape = tracker.track(frame, reply)
    assert "of the DLO's colour wider than 25 mm left out" in shape.message, shape.message
    assert kept.counts["cloud_pts"] > shape.counts["cloud_pts"] + 100, (kept.counts, shape.counts)
    e = errors_mm(shape, truth)
    assert e.mean() < 3.0 and e.max() < 10.0, (e.mean(), e.max())


@pytest.mark.parametrize("lift_m", [0.04, 0.018])
def test_nothing_of_a_box_of_its_colour_is_left_in_the_mask_to_its_corners(lift_m):
    """The box of the DLO's colour 4 cm above the S, and resting on it: every pixel the blob check
    leaves for the cloud lies within 10 mm of the DLO's axis (its radius, the stereo
    depth's noise). The blob, the opening rebuilt from its core, rounds the box's corners off;
    the pieces of the mask left wholly within sqrt(2) of its radius are corners and go with it
    (4 cm above: 6 pixels 65 mm from the DLO stayed, a voxel beside the S)."""
    import cv2

    from cell.tracker.blobs import blob_mask
    from cell.tracker.cloud import cloud_pixels, deproject_pixels
    from cell.tracker.depth import band_image
    from cell.tracker.segment import colour_mask, segment

    rig, frames, length = still_s(3)
    scene, truth = with_box(frames, 2, lift_m)
    frame, _ = ts.render(rig, scene, 2, robot_error_m=ERROR)
    p = curve_params(held_length_m=length)
    band_raw = p.band_raw(frame.depth_scale_m)
    band = band_image(frame, band_raw, p.hole_filling_used)
    seg = segment(frame.color_bgr, band, p)
    blob = blob_mask(seg.contour_mask, colour_mask(frame.color_bgr, seg.roi, p, half=True), seg.roi, band,
                     band_raw[0], frame.color_intrinsics.fx, frame.depth_scale_m, p.dlo_diameter_m,
                     p.closing_kernel_px)
    assert blob is not None and np.count_nonzero(blob) > 2000
    u, v, depth_raw = cloud_pixels(seg, band, cv2.bitwise_not(blob))  # what the cloud is made of
    assert len(u) > 2000  # the S itself
    points = deproject_pixels(frame.color_intrinsics, u, v, depth_raw, frame.depth_scale_m)
    off_mm = ts.distance_to_polyline(points, truth) * 1e3
    assert off_mm.max() < 10.0, (int((off_mm >= 10.0).sum()), off_mm.max())


def test_no_stretch_of_the_dlo_is_taken_for_a_blob(shape_run):
    """Loop, S and U, each frame: nothing of the DLO itself (its bends, the gripper fingers, the
    same-kind DLO on the table, the free end) is wider than a blob, so the mask keeps it whole."""
    name, (rig, frames) = shape_run
    tracker = Tracker(curve_params(), rig.calibration)
    for frame, reply, _, _ in frames:
        shape = tracker.track(frame, reply)
        assert "left out" not in shape.message, (name, shape.message)


def test_depths_weigh_less_than_image_coordinates(monkeypatch):
    """A hose seen from above (the camera's z down onto it) whose depths pass through it
    over 2 cm near the right grip point (a translucent hose: 12 mm too far along the ray,
    in a row): the depth weighs a tenth of the image coordinates, so bending, length and
    the grip point hold the chain near the DLO there; with equal weights it follows the
    stray row."""
    import cell.tracker.curve as curve

    u = np.linspace(0.0, 1.0, 400)
    truth = np.stack([0.4 * u - 0.2, 0.05 * np.sin(np.pi * u), 0.45 + 0.02 * np.sin(np.pi * u)], axis=1)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(truth, axis=0), axis=1))])
    rng = np.random.default_rng(7)
    seen = truth[::5] + rng.normal(0.0, 1.0, (80, 3)) * [0.0005, 0.0005, 0.0015]
    seen[(arc[::5] > 0.03) & (arc[::5] < 0.05), 2] += 0.012
    start = resample(order_by_tree(seen, truth[0], truth[-1]), 40)
    tenth = curve.DEPTH_WEIGHT
    worst = {}
    for weight in (tenth, 1.0):
        monkeypatch.setattr(curve, "DEPTH_WEIGHT", weight)
        chain, _ = register(seen, start, truth[0], truth[-1], curve_params(), arc[-1], 30)
        worst[weight] = ts.distance_to_polyline(chain, truth).max()
    assert tenth == 0.1 and worst[tenth] < 0.006 and worst[1.0] > worst[tenth] + 0.002, worst


@pytest.mark.parametrize("size", [1, 2, 3, 86, 87, 1000])
def test_the_median_is_numpys_to_the_last_bit(size):
    rng = np.random.default_rng(size)
    for _ in range(100):
        values = rng.random(size) ** 3 * 1e-4
        assert median(values) == float(np.median(values))
