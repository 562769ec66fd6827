"""`cell run` of a job on the simulated cell as the integration tests run it."""

from __future__ import annotations

from pathlib import Path

from cell.cli import main

#: how long each job tracks (s): a few dozen frames at the camera's 30 frames/s
DURATION_S = "2.5"


def run_job(job_path: Path, tmp: Path, *extra: str) -> Path:
    """The new log in tmp/logs of `cell run JOB --no-dashboard --duration 2.5`, calibration tmp/calibration.yaml
    (made by the first run in `tmp`, reused by the next)."""
    log_dir = tmp / "logs"
    before = set(log_dir.glob("*.mcap")) if log_dir.exists() else set()
    code = main(["run", str(job_path), "--no-dashboard", "--duration", DURATION_S, "--log-dir", str(log_dir),
                 "--calibration", str(tmp / "calibration.yaml"), *extra])
    assert code == 0, f"cell run {job_path.name} exited {code}"
    (log,) = set(log_dir.glob("*.mcap")) - before
    return log
