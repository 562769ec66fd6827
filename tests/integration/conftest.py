"""Runs of the simulated cell that several integration tests check, each from its own angle: a job's
`cell run` is the expensive part of such a test, so one run per job serves them all."""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from job_runs import run_job  # noqa: E402  (a module of this folder's own: `conftest` names another too)


@pytest.fixture(scope="session")
def job_run(tmp_path_factory):
    """job_run(job_path) -> (log, stdout) of `run_job` in a folder of its own (the run calibrates),
    once per job in a session."""
    runs: dict[Path, tuple[Path, str]] = {}

    def run(job_path: Path) -> tuple[Path, str]:
        if job_path not in runs:
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                log = run_job(job_path, tmp_path_factory.mktemp(job_path.stem))
            runs[job_path] = (log, out.getvalue())
        return runs[job_path]

    return run
