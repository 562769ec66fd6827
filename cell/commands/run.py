"""`cell run JOB`: assemble the cell, run the supervisor with the dashboard, report."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from rich.console import Console

from cell.assembly import BadSetup, RunOptions, assemble
from cell.calibration import CalibrationError
from cell.calibration.policy import calibration_path
from cell.calibration.store import CalibrationFileMissing, load_calibration
from cell.camera import CameraError
from cell.dashboard import DashboardRunner
from cell.exit_codes import ExitCode
from cell.job import load_job
from cell.signals import StopSignals
from cell.snapshots import LatestSnapshot
from cell.supervisor import Supervisor
from cell.text import printable


def run_main(args, **overrides) -> int:
    """Run one job; `overrides` set RunOptions fields (tests use them for faults)."""
    with StopSignals() as stop:  # from the start: a signal while assembling is kept for the supervisor
        return _run(args, stop, overrides)


def _run(args, stop: StopSignals, overrides: dict) -> int:
    job = load_job(args.job)
    job_text = Path(args.job).read_text(encoding="utf-8")
    problem = _option_problem(job, args)
    if problem is not None:
        print(f"cell: {printable(problem)}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    options = RunOptions(robot=args.robot or job.robot.address, camera=args.camera or job.camera.source,
                         log_dir=args.log_dir, calibration_file=getattr(args, "calibration", None),
                         recalibrate=args.recalibrate, reference_log=args.reference,
                         log_format=getattr(args, "log_format", 2), **overrides)
    from cell.joblog import LogWriteError

    live = _open_live(args)
    if isinstance(live, int):
        return live
    try:
        parts = assemble(job, args.job, job_text, options)
    except (BadSetup, CameraError) as exc:
        print(f"cell: {printable(exc)}", file=sys.stderr)
        return _closed(live, ExitCode.BAD_INPUT)
    except (LogWriteError, OSError) as exc:
        print(f"cell: cannot start the job: {printable(exc)}", file=sys.stderr)
        return _closed(live, ExitCode.FAULT)
    if live is not None:
        from cell.live.watch import with_live

        parts = with_live(parts, live)
    console = Console(force_terminal=False) if args.no_dashboard else Console()
    if not console.is_terminal and job.description:  # on a terminal the dashboard's header shows it
        print(f"job {job.name}: {printable(job.description)}", flush=True)
    publish = LatestSnapshot()
    supervisor = Supervisor(job, parts, duration_s=args.duration, on_change=publish)
    stop.forward_to(supervisor.request_stop)
    publish(supervisor)
    runner = DashboardRunner(console, publish.get, refresh_hz=2)
    runner.start()
    try:
        result = supervisor.run()
    finally:
        publish(supervisor, force=True)  # the final screen shows the job's last frame
        runner.stop()
        _closed(live, None)
    stream = sys.stdout if result.exit_code == 0 else sys.stderr
    print(f"cell: {result.state}: {printable(result.message)}", file=stream)
    if result.log_digest:
        print(f"log sha256 chain: {result.log_digest}", file=stream)
    if live is not None:
        print(live.summary(), file=stream)
    print(f"log: {printable(result.log_path)}", flush=True)
    return result.exit_code


def _open_live(args):
    """The live view's feed (listening already), None without --live, or the exit code when it cannot listen."""
    if getattr(args, "live", None) is None:
        return None
    from cell.live.session import LiveError, announce, open_live

    try:
        feed = open_live(args.live, args.live_image_hz)
    except LiveError as exc:
        print(f"cell: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    print(announce(feed), flush=True)
    return feed


def _closed(live, code):
    if live is not None:
        live.close()
    return code


def _option_problem(job, args) -> str | None:
    """What is wrong with the command line's options, checked before anything starts; None if nothing."""
    duration = args.duration
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        return f"--duration {duration:g}: must be a positive number of seconds"
    path = calibration_path(job, args.job, getattr(args, "calibration", None))
    # a missing file is made by calibrating; that must be possible, not fail after the camera started
    existing = next(p for p in path.parents if p.exists())
    if not existing.is_dir():
        return f"calibration file {path}: cannot be made, {existing} is a file, not a folder"
    if args.recalibrate:
        return None
    try:
        load_calibration(path)
    except CalibrationFileMissing:
        pass
    except CalibrationError as exc:
        return f"{exc}; fix or delete the file, or add --recalibrate to calibrate again"
    return None
