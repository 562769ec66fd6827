"""Run every method on every scenario of one job and measure each frame against the truth."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cell.job import load_job
from bench.scoreboard.cell_run import CellRun, run_length_s
from bench.scoreboard.methods import Method, Runner
from bench.scoreboard.metrics import FrameError, frame_error
from bench.scoreboard.scenarios import BY_NAME, Scenario

#: the reference run's frame indices start here: same world, other sensor noise
REFERENCE_INDEX_OFFSET = 1_000_000


@dataclass(frozen=True)
class FrameRecord:
    job: str
    experiment: str
    dlo: str
    scenario: str
    method: str
    k: int  # frame number in the run
    t_s: float  # path time
    status: str
    mean_mm: float
    max_mm: float
    coverage: float
    amse_xy_cm2: float
    amse_xz_cm2: float
    latency_ms: float


@dataclass(frozen=True)
class LastShapes:
    """The last frame of one run: the true centreline and what each method tracked (base frame, m)."""

    job: str
    scenario: str
    truth_base_m: np.ndarray
    tracked_base_m: dict[str, np.ndarray] = field(default_factory=dict)  # method -> (N, 3); (0, 3) if lost


def evaluate_job(job_path: str, scenarios: list[Scenario], methods: list[Method], frames: int,
                 last_shapes: list[LastShapes] | None = None) -> list[FrameRecord]:
    """Every (scenario, method, frame) of one job, in that order; each run's last frame appended
    to `last_shapes` when given."""
    job = load_job(job_path)
    run_s = run_length_s(job)
    clean_job = BY_NAME["clean"].job(job, run_s)
    calibration = CellRun(clean_job, frames).calibration()
    records: list[FrameRecord] = []
    for scenario in scenarios:
        variant = scenario.job(job, run_s)
        reference = None
        if scenario.reference:
            reference = list(CellRun(clean_job, frames, index_offset=REFERENCE_INDEX_OFFSET).frames())
        runners = [Runner(m, variant, calibration, reference) for m in methods]
        for k, cell_frame in enumerate(CellRun(variant, frames).frames()):
            last = LastShapes(job.name, scenario.name, cell_frame.truth_base_m)
            for method, runner in zip(methods, runners):
                result = runner.step(cell_frame)
                last.tracked_base_m[method.name] = result.points_base_m
                if result.status == "lost":
                    error = FrameError(float("nan"), float("nan"), 0.0)
                else:
                    error = frame_error(result.points_base_m, cell_frame.truth_base_m)
                records.append(FrameRecord(job.name, job.experiment, job.dlo, scenario.name, method.name, k,
                                           cell_frame.t_s, result.status, error.mean_mm, error.max_mm,
                                           error.coverage, result.amse_xy_cm2, result.amse_xz_cm2,
                                           result.latency_ms))
        if last_shapes is not None:
            last_shapes.append(last)
    return records
