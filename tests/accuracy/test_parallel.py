"""The scoreboard on a local Dask cluster gives the same records as in one process, in the same order."""

import math
from pathlib import Path

import numpy as np
import pytest

from bench.scoreboard import parallel

ROOT = Path(__file__).resolve().parents[2]


def _accuracy(records):
    """Everything but the time per frame; NaN (nothing tracked) as None so that it compares equal."""
    def value(v):
        return None if isinstance(v, float) and math.isnan(v) else v
    return [tuple(value(v) for k, v in vars(r).items() if k != "latency_ms") for r in records]


def test_dask_and_one_process_give_the_same_records():
    tasks = parallel.tasks_for([ROOT / "jobs" / "loop_dlo7.yaml"], ["clean", "hand"], ["default", "cpd"], 3)
    here_done = parallel.run_in_process(tasks)
    finished = []
    dask_done = parallel.run_on_dask(tasks, workers=2, progress=finished.append)
    here, on_dask = parallel.records_of(here_done), parallel.records_of(dask_done)
    assert sorted(d.task.scenario for d in finished) == ["clean", "hand"]
    assert len(here) == 2 * 2 * 3
    assert [(r.scenario, r.method, r.k) for r in here] == [
        (s, m, k) for s in ("clean", "hand") for k in range(3) for m in ("default", "cpd")]
    assert _accuracy(on_dask) == _accuracy(here)
    assert all(r.latency_ms > 0 for r in on_dask)
    for a, b in zip(here_done, dask_done):  # the last frames' shapes too, to the bit
        assert a.last.scenario == b.last.scenario and (a.last.truth_base_m == b.last.truth_base_m).all()
        assert all((a.last.tracked_base_m[m] == b.last.tracked_base_m[m]).all() for m in ("default", "cpd"))


def test_a_running_scheduler_gets_the_tasks():
    from distributed import LocalCluster

    tasks = parallel.tasks_for([ROOT / "jobs" / "u_hanging_dlo3.yaml"], ["clean"], ["curve"], 2)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        remote = parallel.run_on_dask(tasks, scheduler=cluster.scheduler_address)
        assert len(cluster.scheduler.workers) == 1  # the caller's cluster is still up: not closed by the run
    assert _accuracy(parallel.records_of(remote)) == _accuracy(parallel.records_of(parallel.run_in_process(tasks)))


def test_a_rate_takes_each_runs_frames_that_often_from_its_start_to_its_end():
    """--rate: as many frames as each job's run needs at that rate (a 6 s and a 4.3 s run), not
    one count for all."""
    from bench.scoreboard.cell_run import frames_at, run_length_s
    from cell.job import load_job

    jobs = [ROOT / "jobs" / "loop_dlo7.yaml", ROOT / "jobs" / "sinusoid_2d_dlo1.yaml"]
    done = parallel.run_in_process(parallel.tasks_for(jobs, ["clean"], ["thesis"], 3, rate_hz=2.0))
    for d, job in zip(done, jobs):
        run_s = run_length_s(load_job(job))
        assert 4.0 < run_s < 7.0
        times = np.array([r.t_s for r in d.records])
        assert len(times) == frames_at(2.0, run_s) == int(np.ceil(2.0 * run_s)) + 1
        assert times[0] == 0.0 and times[-1] == pytest.approx(run_s)
        assert np.diff(times).max() <= 0.5 + 1e-9
    assert frames_at(30.0, 10.0) == 301
