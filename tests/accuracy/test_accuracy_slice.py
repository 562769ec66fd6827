"""A slice of the scoreboard (bench/accuracy.py) as a guard: the default tracker on two jobs,
clean and occluded, a few frames each, on the simulated cell, within the error bounds."""

from pathlib import Path

import numpy as np
import pytest

from bench.scoreboard.evaluate import evaluate_job
from bench.scoreboard.methods import BY_NAME as METHODS
from bench.scoreboard.metrics import distance_to_polyline_m, frame_error, resample
from bench.scoreboard.report import MAX_BOUND_MM, MEAN_BOUND_MM, summaries, within_bounds
from bench.scoreboard.scenarios import BY_NAME as SCENARIOS
from cell.sim.metrics import point_to_polyline_m

ROOT = Path(__file__).resolve().parents[2]
FRAMES = 8
SLICE = (("quadratic_dlo8", ("clean", "touching+ref")), ("sinusoid_2d_dlo3", ("clean", "hand")))


@pytest.fixture(scope="module")
def records():
    out = []
    for job, scenarios in SLICE:
        out += evaluate_job(str(ROOT / "jobs" / f"{job}.yaml"), [SCENARIOS[s] for s in scenarios],
                            [METHODS["default"], METHODS["thesis"]], FRAMES)
    return out


def test_the_default_tracker_is_within_the_bounds(records):
    runs = summaries(records)
    for job, scenarios in SLICE:
        for scenario in scenarios:
            s = runs[(job, scenario, "default")]
            assert s.frames == FRAMES and s.lost == 0
            assert within_bounds(s), (f"{job}/{scenario}: {s.mean_mm:.2f} mm mean, {s.max_mm:.1f} mm max "
                                      f"(bounds {MEAN_BOUND_MM} / {MAX_BOUND_MM} mm)")
            assert s.coverage > 0.95


def test_the_slice_is_deterministic_and_the_thesis_is_measured_on_the_same_frames(records):
    again = evaluate_job(str(ROOT / "jobs" / "quadratic_dlo8.yaml"), [SCENARIOS["clean"]],
                         [METHODS["default"], METHODS["thesis"]], FRAMES)
    first = [r for r in records if r.job == "quadratic_dlo8" and r.scenario == "clean"]
    # repr: exact for floats, and the curve model's nan AMSE equals itself
    strip = lambda rs: [(r.method, r.k, r.status, r.mean_mm, r.max_mm, r.coverage, repr(r.amse_xy_cm2))  # noqa: E731
                        for r in rs]
    assert strip(again) == strip(first)
    runs = summaries(records)
    # the thesis's pipeline fits the visible surface: a few millimetres off the axis
    assert runs[("quadratic_dlo8", "clean", "thesis")].mean_mm > runs[("quadratic_dlo8", "clean", "default")].mean_mm


def test_the_metric_is_the_projects_distance_to_a_polyline():
    t = np.linspace(0, 1, 60)
    truth = np.stack([0.5 * t, 0.05 * np.sin(4 * t), 0.02 * t ** 2], 1)
    tracked = np.vstack([truth[::3], truth[-1:]]) + [0.0, 0.002, 0.001]
    fine = distance_to_polyline_m(resample(tracked), truth)
    exact = point_to_polyline_m(resample(tracked), truth)
    assert np.max(np.abs(fine - exact)) < 1e-4
    e = frame_error(tracked, truth)
    assert e.mean_mm == pytest.approx(np.mean(exact) * 1e3, abs=0.1) and e.coverage == 1.0
    half = frame_error(truth[:30], truth)  # a shape that stops halfway covers about half
    assert half.mean_mm < 0.1 and 0.45 < half.coverage < 0.6


def _default_within_and_better_than(job, scenario, without, frames):
    """The default and the method `without` (the default less one improvement) on one run: the
    default within the bounds, its worst frame more than 3 mm better than the other's. Both summaries."""
    records = evaluate_job(str(ROOT / "jobs" / f"{job}.yaml"), [SCENARIOS[scenario]],
                           [METHODS["default"], METHODS[without]], frames)
    runs = summaries(records)
    default, other = runs[(job, scenario, "default")], runs[(job, scenario, without)]
    assert within_bounds(default), f"{default.mean_mm:.2f} mm mean, {default.max_mm:.1f} mm max"
    assert other.max_mm > default.max_mm + 3.0, (other.max_mm, default.max_mm)
    return default, other


def test_a_translucent_hose_beside_a_hand_keeps_its_own_depth():
    """linear_dlo4 with a hand resting on it (the scoreboard's run, all its frames): the holes of the
    translucent hose beside the hand, filled from the left, took the hand's depth and drew the curve
    up to it (outside the bounds before each DLO's chain bent by its own stiffness, 4.6 mm worse at
    the worst frame since); the default fills a run of holes from its farther end."""
    _default_within_and_better_than("linear_dlo4", "hand", "-farther", 30)


def test_a_stiff_hose_under_the_arm_is_bridged_by_its_own_stiffness():
    """quadratic_dlo4 (the 8 mm compressed-air hose, 0.67 m bending length) with the arm over its
    right end, 15 frames: bending the chain by the hose's own stiffness keeps the hidden end on
    its arch; bent like the Ethernet cable's (curve_bending alone) it sags out of the bounds."""
    own, alike = _default_within_and_better_than("quadratic_dlo4", "arm", "-stiffness", 15)
    assert not within_bounds(alike) and alike.mean_mm > own.mean_mm + 0.5, (alike.mean_mm, own.mean_mm)


def test_the_loop_turning_between_dropped_frames_is_followed_by_a_fresh_chain():
    """The 6 cm loop at the frame times of a live `cell run` that dropped frames at its start (camera
    frames 33 to 133 ms apart while the grippers turn fastest), the job's own tracker.
    Half the loop leaves the tube around its last shape; the fresh chain through the whole cloud
    explains the tube's own points up to 2.4 times worse than the warm chain (half the tube holds the
    loop where it was) and must be taken all the same: at a guard of 1.5 the warm chain stayed about
    20 mm off for eight frames."""
    from bench.scoreboard.cell_run import CellRun
    from cell.job import load_job
    from cell.tracker import Tracker

    job = load_job(ROOT / "jobs" / "loop_dlo7.yaml")
    camera_ms = np.array([0.0, 33.3, 66.6, 133.3, 166.6, 233.3, 366.6, 466.6, 600.0, 733.3, 800.0, 833.3])
    # the path times of the live run's frames
    run = CellRun(job, len(camera_ms), times_s=0.1 + camera_ms / 1000.0)
    tracker = Tracker(job.tracker, run.calibration())
    errors = [frame_error(tracker.track(f.frame, f.reply).points_base_m, f.truth_base_m).mean_mm for f in run.frames()]
    assert max(errors) < 5.0, np.round(errors, 1)
