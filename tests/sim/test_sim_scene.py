"""Scripted occluders, the robot arm, distractors and the preview of the simulated cell."""

import cv2
import numpy as np
import pytest
from sim_support import job_path

from cell.job import parse_job
from cell.sim import preview
from cell.sim.poses import final_clamp_poses
from cell.sim.scene import LABELS, SimScene


def job_with(scene_yaml: str, name: str = "quadratic_dlo3"):
    text = job_path(name).read_text()
    start = text.index("  distractors:")  # the scene's last two keys: replaced by the script's
    return parse_job(text[:start] + scene_yaml, "scripted.yaml")


def selected(image, job):
    hsv = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)
    return cv2.inRange(hsv, np.array(job.hsv_lower, np.uint8), np.array(job.hsv_upper, np.uint8)) > 0


OCCLUDERS = """  distractors:
  - from_base_m: [0.22, -0.25]
    to_base_m: [0.45, -0.15]
  occluders:
  - kind: hand
    start_s: 1.0
    end_s: 3.0
    from_fraction: 0.3
    to_fraction: 0.7
  - kind: box
    start_s: 2.0
    end_s: 2.5
    from_fraction: 0.8
    to_fraction: 0.8
  - kind: same_colour_above
    start_s: 4.0
    end_s: 5.0
  - kind: same_colour_touching
    start_s: 6.0
    end_s: 7.0
  - kind: arm
    start_s: 8.0
    end_s: 9.0
    from_fraction: 0.9
    to_fraction: 0.9
"""


@pytest.fixture(scope="module")
def scripted():
    job = job_with(OCCLUDERS)
    return job, SimScene(job), final_clamp_poses(job)


def test_each_occluder_shows_only_in_its_window(scripted):
    job, scene, poses = scripted
    expected = {1.5: {"hand0"}, 2.2: {"hand0", "box1"}, 4.5: {"same_colour_above2"},
                6.5: {"same_colour_touching3"}, 8.5: {"arm4"}, 9.5: set()}
    for t, present in expected.items():
        masks = scene.render(t, *poses).truth.occluder_masks
        assert set(masks) == {"hand0", "box1", "same_colour_above2", "same_colour_touching3", "arm4"}
        assert {k for k, m in masks.items() if m.sum() > 200} == present, t


def test_the_hand_slides_along_the_dlo(scripted):
    job, scene, poses = scripted
    centres = []
    for t in (1.0, 3.0):
        frame = scene.render(t, *poses)
        centres.append(np.argwhere(frame.truth.occluder_masks["hand0"]).mean(axis=0))
        assert frame.truth.dlo_mask.sum() > 0
    assert np.linalg.norm(centres[1] - centres[0]) > 50  # pixels, 40 % of the DLO apart


def test_same_colour_objects_pass_the_dlos_band_and_the_raised_one_is_nearer(scripted):
    job, scene, poses = scripted
    depth = {}
    for t, key in ((4.5, "same_colour_above2"), (6.5, "same_colour_touching3")):
        frame = scene.render(t, *poses)
        mask = frame.truth.occluder_masks[key]
        assert selected(frame.color_bgr, job)[mask].mean() > 0.9
        aligned = preview.align_depth_to_color(frame.depth_z16, scene.profile)
        depth[key] = np.median(aligned[mask & (aligned > 0)]) * scene.profile.depth_scale_m
    assert depth["same_colour_touching3"] - depth["same_colour_above2"] == pytest.approx(0.04, abs=0.01)


def test_the_arm_hides_the_dlo_end_next_to_its_gripper(scripted):
    job, scene, poses = scripted
    free = scene.render(9.5, *poses)
    covered = scene.render(8.5, *poses)
    held = free.truth.dlo_mask
    width = held.shape[1]
    left_end = held.copy()
    left_end[:, : int(0.6 * width)] = False  # the left gripper is on the image's right
    assert covered.truth.dlo_mask[left_end].mean() < 0.7 * free.truth.dlo_mask[left_end].mean()
    assert (covered.truth.occluder_masks["arm4"] & left_end).sum() > 0


def test_an_arm_seen_from_the_side_hides_the_end_not_the_whole_dlo():
    """The hanging U's camera looks from the front, nearly level with the grippers: the arm link
    passes its clearance from the DLO along the line of sight, not that height above it (most of
    the way to the lens), so the rest of the U stays in view, in colour and in depth."""
    arm = "  distractors: []\n  occluders:\n  - kind: arm\n    start_s: 1.0\n    end_s: 9.0\n" \
          "    from_fraction: 0.12\n    to_fraction: 0.12\n"
    job = job_with(arm, "u_hanging_dlo3")
    scene, poses = SimScene(job), final_clamp_poses(job)
    free, covered = scene.render(0.5, *poses), scene.render(5.0, *poses)
    held = free.truth.dlo_mask.sum()
    assert 0.3 * held < covered.truth.dlo_mask.sum() < 0.9 * held
    aligned = preview.align_depth_to_color(covered.depth_z16, scene.profile) * scene.profile.depth_scale_m
    near, far = job.tracker.depth_band_m
    in_band = covered.truth.dlo_mask & (aligned >= near) & (aligned <= far)
    assert in_band.sum() > 0.3 * held  # the depth camera sees it too


def test_distractor_lies_on_the_table_in_the_dlos_colour(scripted):
    job, scene, poses = scripted
    frame = scene.render(9.5, *poses)
    distractor = frame.truth.labels == LABELS["distractor"]
    assert distractor.sum() > 500
    assert selected(frame.color_bgr, job)[distractor].mean() > 0.85
    aligned = preview.align_depth_to_color(frame.depth_z16, scene.profile) * scene.profile.depth_scale_m
    table = frame.truth.labels == LABELS["table"]
    near = distractor & (aligned > 0)
    gap = np.median(aligned[table & (aligned > 0)]) - np.median(aligned[near])
    assert 0.0 < gap < 0.05  # lying on the table: beyond any band around the held DLO


def test_preview_writes_the_thesis_figures_and_refuses_a_bad_job(tmp_path, capsys):
    assert preview.main([str(job_path("sinusoid_2d_dlo3")), "--out", str(tmp_path), "--frames", "2"]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert len(names) == 8 and {n.split("_", 1)[1] for n in names} == {
        "color.png", "depth.png", "filtered.png", "truth.png"}
    image = cv2.imread(str(tmp_path / names[-1]))
    assert image.shape == (480, 848, 3)
    assert preview.main([str(tmp_path / "missing.yaml"), "--out", str(tmp_path)]) == 2
    assert "missing.yaml" in capsys.readouterr().err
