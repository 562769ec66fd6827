"""Shared pieces of the fault tests: paths, the CLI in-process and as a terminal command."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MAIN_JOB = ROOT / "jobs" / "quadratic_dlo8.yaml"
BAD_JOBS = Path(__file__).resolve().parent / "bad_jobs"


@dataclass(frozen=True)
class Outcome:
    code: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return [line for line in self.err.splitlines() if line.strip()]


def cli(argv: list[str], capsys) -> Outcome:
    """`cell ARGV` in-process; argparse's usage errors (SystemExit) count as their exit code."""
    from cell.cli import main

    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 2
    captured = capsys.readouterr()
    return Outcome(code, captured.out, captured.err)


def cell_env() -> dict[str, str]:
    """The environment of a `cell` subprocess: this worktree's package first."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    return env


def cell_command(argv: list[str], cwd: Path | None = None, timeout_s: float = 120.0) -> Outcome:
    """`cell ARGV` as an operator runs it: its own process, its own terminal streams."""
    done = subprocess.run([sys.executable, "-m", "cell.cli", *map(str, argv)], cwd=cwd or ROOT,
                          env=cell_env(), capture_output=True, text=True, timeout=timeout_s)
    return Outcome(done.returncode, done.stdout, done.stderr)


def record_simulated_cell(job_path: Path, path: Path, frames: int, compressed: bool = True) -> Path:
    """A RealSense recording (.db3) of `frames` frames of the job's simulated cell, grippers where the path starts.

    Recorded through pyrealsense2's recorder from the synthetic D435i, as `--camera sim` streams it;
    `compressed`: the recorder's lossless image compression (its default).
    """
    from cell.assembly import ReportedPoses, SimulatedScene
    from cell.camera import open_camera
    from cell.job import load_job

    job = load_job(job_path)
    scene = SimulatedScene(job, ReportedPoses(job).clamp_poses_base)
    camera = open_camera("sim", job_camera=job.camera, render=scene.render, profile=scene.geometry, realtime=False,
                         record_to=path, record_compressed=compressed)
    camera.start()
    try:
        for _ in range(frames):
            camera.next_frame(timeout_s=5.0)
    finally:
        camera.stop()
    return path
