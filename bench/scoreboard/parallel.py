"""Where the scoreboard's runs execute: on Dask, or in this process, with the same records.

A task is one job and one scenario with every method (`evaluate_job` on that scenario
alone: its own calibration, its own reference run); everything in it is seeded, so a
task gives the same records wherever it runs, but for the times per frame. Results
come back in task order whatever order the tasks finish in, so the records of a Dask
run and of a run in one process are the same list.

- `run_on_dask(tasks, workers=N)`: a local cluster of N worker processes, one thread
  each, each pinned to one of this process's cores (times per frame are one core's);
- `run_on_dask(tasks, scheduler=ADDRESS)`: the workers of a running Dask scheduler.
  They need the `cell` package and this checkout's `bench/` importable (start them from
  the checkout: `PYTHONPATH=. dask worker ADDRESS --nthreads 1`); they are not pinned;
- `run_in_process(tasks)`: one task after the other, here.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Callable

from distributed import Client, LocalCluster, WorkerPlugin, as_completed

from bench.scoreboard.cell_run import frames_at, run_length_s
from bench.scoreboard.evaluate import FrameRecord, LastShapes, evaluate_job
from bench.scoreboard.methods import BY_NAME as METHODS
from bench.scoreboard.scenarios import BY_NAME as SCENARIOS
from cell.job import load_job

#: the single-threaded BLAS/OpenMP every worker runs with, as the one-process run does
SINGLE_THREAD_ENV = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                                      "NUMEXPR_NUM_THREADS")}


@dataclass(frozen=True)
class Task:
    job_path: str
    scenario: str
    methods: tuple[str, ...]
    frames: int

    @property
    def name(self) -> str:
        return f"{os.path.splitext(os.path.basename(self.job_path))[0]}/{self.scenario}"


@dataclass(frozen=True)
class Done:
    task: Task
    records: list[FrameRecord]
    last: LastShapes  # the run's last frame
    seconds: float


def records_of(results: list[Done]) -> list[FrameRecord]:
    return [record for done in results for record in done.records]


def tasks_for(job_paths, scenario_names, method_names, frames, rate_hz: float | None = None) -> list[Task]:
    """Every job x scenario, jobs outermost (the records' order); `rate_hz`: each job's frames at that
    rate over its run instead of `frames`."""
    counts = {p: frames if rate_hz is None else frames_at(rate_hz, run_length_s(load_job(p))) for p in job_paths}
    return [Task(str(p), s, tuple(method_names), counts[p]) for p in job_paths for s in scenario_names]


def evaluate(task: Task) -> Done:
    start = time.perf_counter()
    last: list[LastShapes] = []
    records = evaluate_job(task.job_path, [SCENARIOS[task.scenario]], [METHODS[m] for m in task.methods],
                           task.frames, last)
    return Done(task, records, last[0], time.perf_counter() - start)


def run_in_process(tasks: list[Task], progress: Callable[[Done], None] = lambda done: None) -> list[Done]:
    """Every task here, one after the other; their results in task order."""
    import cv2

    cv2.setNumThreads(1)  # as on a worker
    out = []
    for task in tasks:
        out.append(evaluate(task))
        progress(out[-1])
    return out


class PinToCore(WorkerPlugin):
    """Dask worker plugin: worker i of a local cluster runs on core cores[i mod n], OpenCV on one thread."""

    def __init__(self, cores: list[int]):
        self.cores = list(cores)

    def setup(self, worker) -> None:
        import cv2

        index = int(worker.name) if str(worker.name).isdigit() else 0
        os.sched_setaffinity(0, {self.cores[index % len(self.cores)]})
        cv2.setNumThreads(1)


def default_workers() -> int:
    return len(os.sched_getaffinity(0))


def run_on_dask(tasks: list[Task], workers: int | None = None, scheduler: str | None = None,
                progress: Callable[[Done], None] = lambda done: None) -> list[Done]:
    """The tasks on a local cluster of `workers` processes (default: one per core), or on `scheduler`;
    their results in task order."""
    cluster = None
    if scheduler is None:
        workers = workers or default_workers()
        # ":0": the cluster's HTTP server on a free port, beside any other cluster on the machine
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               env=SINGLE_THREAD_ENV)
    try:
        with Client(cluster if cluster is not None else scheduler) as client:
            if cluster is not None:
                client.register_plugin(PinToCore(sorted(os.sched_getaffinity(0))), name="pin-to-core")
            # pure=False: a task is submitted once per run, never deduplicated against an earlier one
            futures = [client.submit(evaluate, task, pure=False, key=f"scoreboard-{i}-{task.name}")
                       for i, task in enumerate(tasks)]
            by_key = {}
            for future in as_completed(futures):
                done = future.result()
                progress(done)
                by_key[future.key] = done
            return [by_key[future.key] for future in futures]
    finally:
        if cluster is not None:
            cluster.close()
