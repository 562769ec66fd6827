"""Every job of jobs/ runs on the simulated cell through `cell run`, and what it
tracked stays within 5 mm mean of the simulator's ground truth.

Real parts throughout: the robot simulator on loopback TCP, the synthetic D435i
through pyrealsense2's software device, the tracker, the job log (whose
/sim/truth channel holds the truth each frame was rendered from). Jobs with an
occluder of the DLO's own colour touching the DLO get a reference run of the same
job without occluders first (thesis 4.6.1), passed with --reference.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from cell.joblog import LogContents, read_log
from cell.job import load_job
from cell.sim.metrics import point_to_polyline_m
from job_runs import run_job

ROOT = Path(__file__).resolve().parents[2]
JOBS = sorted((ROOT / "jobs").glob("*.yaml"))
MEAN_ERROR_LIMIT_MM = 5.0


def _without_occluders(job_path: Path, tmp: Path) -> Path:
    document = yaml.safe_load(job_path.read_text())
    document["scene"]["occluders"] = []
    document["name"] = document["name"] + "_reference"
    path = tmp / f"{document['name']}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def _mean_error_mm(contents: LogContents) -> tuple[float, int]:
    errors = []
    for index, shape in contents.shapes.items():
        truth = contents.truths.get(index)
        if shape.status == "lost" or truth is None:
            continue
        errors.append(point_to_polyline_m(shape.points_base_m, truth.centreline_base_m).mean() * 1000)
    return float(np.mean(errors)), len(errors)


@pytest.mark.slow
@pytest.mark.parametrize("job_path", JOBS, ids=lambda p: p.stem)
def test_job_runs_on_the_simulated_cell_within_5_mm_of_the_truth(job_path, tmp_path, job_run):
    job = load_job(job_path)
    if any(o.kind == "same_colour_touching" for o in job.scene.occluders):
        reference = run_job(_without_occluders(job_path, tmp_path), tmp_path)
        log = run_job(job_path, tmp_path, "--reference", str(reference))
    else:
        log, _ = job_run(job_path)  # the run other tests check too (tests/integration/conftest.py)
    contents = read_log(log)
    assert contents.seal is not None and contents.seal.outcome == "done"
    mean_mm, frames = _mean_error_mm(contents)
    assert frames >= 10, f"only {frames} frames tracked with ground truth"
    assert mean_mm < MEAN_ERROR_LIMIT_MM, f"{job_path.stem}: tracked shape {mean_mm:.2f} mm mean from the truth"
