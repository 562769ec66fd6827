"""Occlusion by an object of the DLO's own colour touching it (thesis 4.6.1).

A reference run of the same path without the occluder provides, per frame, the contour
mask and the gripper positions. The live run meets the reference by path progress:
its frame 1 was taken at 72 % of the path, nearest to the reference's frame 3 (75 %).
"""

import numpy as np
import pytest

import tracker_scene as ts
from cell.tracker import MaskCrop, ReferenceMasks, Tracker, TrackerError, reference_masks
from cell.tracker.literal import LibrealsenseCameraSide, track_literal
from cell.tracker.occlusion import StillClock

OCCLUDER_M = (0.03, 0.02, 0.012)


def _scene(progress, occluded=False):
    return ts.along_quadratic_path(progress, occluded, occluder_m=OCCLUDER_M)


@pytest.fixture(scope="module")
def run():
    rig = ts.d435_rig()
    params = ts.params_for("DLO7")
    reference = [ts.render(rig, _scene(s), i) for i, s in enumerate(np.linspace(0, 1, 5))]
    masks = reference_masks(reference, params, rig.calibration)
    live = _scene(0.72, occluded=True)
    frame, reply = ts.render(rig, live, 1)
    return rig, params, masks, live, frame, reply


def test_the_reference_mask_removes_the_occluder(run):
    rig, params, masks, live, frame, reply = run
    truth = ts.truth_cam_m(rig, live)
    plain = Tracker(params, rig.calibration).track(frame, reply)
    recovered = Tracker(params, rig.calibration, masks).track(frame, reply)
    error_plain = ts.distance_to_polyline(plain.points_cam_m, truth).mean()
    error_recovered = ts.distance_to_polyline(recovered.points_cam_m, truth).mean()
    assert error_plain > 5e-3, "the occluder should corrupt the fit without a reference"
    assert error_recovered < 2e-3
    assert recovered.counts["reference_frame"] == 3 and frame.index == 1
    assert recovered.counts["reference_px"] < recovered.counts["contour_px"]
    assert "ANDed with reference frame 3" in recovered.message


def test_the_and_is_the_thesis_bitwise_and(run):
    rig, params, masks, live, frame, reply = run
    shape = Tracker(params, rig.calibration, masks).track(frame, reply)
    with LibrealsenseCameraSide(frame) as cam:
        lit = track_literal(frame, reply, params, rig.calibration, cam, reference_mask=masks.mask(3).to_image())
    assert shape.counts["reference_px"] == np.count_nonzero(lit.contour_mask)
    assert shape.counts["cloud_pts"] == len(lit.cloud)
    assert np.abs(shape.points_cam_m - lit.points_cam).max() < 1e-4


def test_matching_is_by_gripper_positions():
    entries = [((0.4, -0.2 + 0.01 * i, 0.1), (0.4, 0.2 - 0.01 * i, 0.1), np.eye(8, dtype=np.uint8) * (i + 1))
               for i in range(6)]
    masks = ReferenceMasks(entries[::-1])  # frame order does not matter, positions do
    index, distance = masks.match((0.4, -0.17, 0.1), (0.4, 0.17, 0.1))
    assert index == 2 and distance == pytest.approx(0.0, abs=1e-12)
    index, distance = masks.match((0.4, -0.1749, 0.1), (0.4, 0.1749, 0.1))
    assert index == 2 and distance == pytest.approx(np.sqrt(2) * 0.0049, rel=1e-6)
    assert len(masks) == 6 and masks.image_shape == (8, 8)


def test_grippers_standing_still_are_matched_by_how_long_they_have():
    """Three frames moving, then five where the grippers stand still while the DLO changes (a
    gripper turning in place): every still frame is 0 mm away, so the one whose grippers had
    stood still as long as the live ones is taken; without the replies' times, the first."""
    still = ((0.4, -0.06, 0.15), (0.4, 0.06, 0.15))
    places = [((0.4, -0.09 + 0.01 * i, 0.15), (0.4, 0.09 - 0.01 * i, 0.15)) for i in range(3)] + [still] * 5
    masks = [np.eye(8, dtype=np.uint8) * (i + 1) for i in range(len(places))]
    timed = ReferenceMasks([(r, l_, m, 2.0 + 0.25 * i) for i, ((r, l_), m) in enumerate(zip(places, masks))])
    untimed = ReferenceMasks([(r, l_, m) for (r, l_), m in zip(places, masks)])
    for still_s, expected in ((0.0, 3), (0.26, 4), (0.7, 6), (30.0, 7)):
        assert timed.match(*still, still_s=still_s) == (expected, 0.0)
        assert untimed.match(*still, still_s=still_s) == (3, 0.0)
    assert timed.match(*places[1], still_s=5.0)[0] == 1  # moving: the place decides


def test_the_still_clock_restarts_when_the_grippers_move():
    clock = StillClock()
    a, b = ((0.4, -0.06, 0.15), (0.4, 0.06, 0.15)), ((0.4, -0.06, 0.15), (0.4, 0.0601, 0.15))
    assert [clock.still_s(*a, t) for t in (1.0, 1.5, 3.0)] == [0.0, 0.5, 2.0]
    assert clock.still_s(*b, 3.1) == pytest.approx(2.1)  # 0.1 mm: the same place
    moved = ((0.4, -0.06, 0.15), (0.4, 0.062, 0.15))
    assert clock.still_s(*moved, 3.2) == 0.0 and clock.still_s(*moved, 3.5) == pytest.approx(0.3)
    assert clock.still_s(*moved, 1.0) == 0.0  # a clock that went back (another run) starts again


def test_mask_crops_round_trip():
    image = np.zeros((50, 70), np.uint8)
    image[10:20, 30:45] = 7
    crop = MaskCrop.from_image(image)
    assert crop.mask.shape == (10, 15) and np.array_equal(crop.to_image(), (image > 0) * np.uint8(255))
    assert MaskCrop.from_image(np.zeros((5, 5))).to_image().shape == (5, 5)


@pytest.mark.parametrize("entries,words", [
    ([], "at least one"),
    ([((0, 0), (0, 0, 0), np.zeros((4, 4)))], "3 finite numbers"),
    ([((0, 0, np.nan), (0, 0, 0), np.zeros((4, 4)))], "3 finite numbers"),
    ([((0, 0, 0), (0, 0, 0), np.zeros(4))], "2-D"),
    ([((0, 0, 0), (0, 0, 0), np.zeros((4, 4))), ((0, 0, 0), (0, 0, 0), np.zeros((5, 4)))], "the first one"),
    ([(1, 2)], "must be"),
    ([((0, 0, 0), (0, 0, 0), np.zeros((4, 4)), 1.0, 2.0)], "must be"),
    ([((0, 0, 0), (0, 0, 0), np.zeros((4, 4)), "soon")], "must be"),
])
def test_bad_references_raise_a_tracker_error(entries, words):
    with pytest.raises(TrackerError, match=words):
        ReferenceMasks(entries)


def test_a_reference_of_another_image_size_is_refused(run):
    rig, params, masks, live, frame, reply = run
    small = ReferenceMasks([((0, 0, 0), (0, 0, 0), np.zeros((10, 10)))])
    with pytest.raises(TrackerError, match="reference masks are 10x10"):
        Tracker(params, rig.calibration, small).track(frame, reply)
