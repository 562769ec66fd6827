"""Command-line entry points of the robot link, wired into `cell` by cell/cli.py.

- `cell robot-sim JOB.yaml [--host H] [--port P]`: a simulated robot controller for
  a supervisor running elsewhere; prints its address and every state change, runs
  until SHUTDOWN, Ctrl-C or SIGTERM (its own handlers: started as a shell's
  background job it would otherwise inherit SIGINT ignored and never stop on it).
- `cell rapid export JOB.yaml [JOB.yaml ...] DIR`: write the jobs' RAPID data modules.

Also runnable as `python -m cell.rapid.cli robot-sim ...` / `... export ...`.
"""

from __future__ import annotations

import argparse
import sys
import time

from cell.exit_codes import ExitCode
from cell.job import JobError, load_job
from cell.rapid.export import ExportError, export_job
from cell.rapid.simulator import RobotSimulator
from cell.signals import StopSignals
from cell.text import printable

#: how often the foreground wakes up to notice a stop signal while the server runs (s)
_POLL_S = 0.2


def _parse(parser: argparse.ArgumentParser, argv: list[str] | None):
    try:
        return parser.parse_args(argv), None
    except SystemExit as exc:  # --help or a usage error, already printed by argparse
        return None, ExitCode.OK if exc.code in (0, None) else ExitCode.BAD_INPUT


def robot_sim_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cell robot-sim", description="Run a simulated YuMi controller that "
                                     "speaks the RAPID link protocol for one job.")
    parser.add_argument("job", help="job YAML file")
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    parser.add_argument("--port", type=int, default=None, help="port (default: the job's robot.port; 0 = any free)")
    args, code = _parse(parser, argv)
    if args is None:
        return code
    try:
        job = load_job(args.job)
    except JobError as exc:
        print(f"cell robot-sim: {exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    t0 = time.monotonic()

    def show(when: float, text: str) -> None:
        print(f"[{when - t0:9.3f} s] {text}", flush=True)

    port = job.robot.port if args.port is None else args.port
    with StopSignals() as stop:  # before the address is printed: whoever read it may signal at once
        sim = RobotSimulator(job, host=args.host, port=port, on_event=show)
        try:
            sim.start()
        except OSError as exc:
            print(f"cell robot-sim: cannot listen on {args.host}:{port}: {exc.strerror or exc}", file=sys.stderr)
            return ExitCode.FAULT
        host, bound = sim.address
        try:
            print(f"robot simulator for job {job.name} at {host}:{bound} (path {sim.trajectory.duration_s:.2f} s, "
                  f"watchdog {job.robot.watchdog_s:.1f} s)", flush=True)
            # a simulator for one job: it ends with the job, or with a stop signal
            while not sim.wait_shutdown(_POLL_S) and stop.reason is None:
                pass
        finally:
            sim.stop()
        if stop.reason is not None:
            print(f"cell robot-sim: interrupted ({stop.reason})", file=sys.stderr)
            return ExitCode.INTERRUPTED
    return ExitCode.OK


def rapid_export_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cell rapid export", description="Write the RAPID data modules of "
                                     "jobs (per arm: path, speed, zone, tool_grip; socket task: link settings).")
    parser.add_argument("jobs", nargs="+", metavar="JOB.yaml")
    parser.add_argument("dir", metavar="DIR", help="output folder, laid out like RAPID/")
    args, code = _parse(parser, argv)
    if args is None:
        return code
    for path in args.jobs:
        try:
            written = export_job(load_job(path), args.dir)
        except (JobError, ExportError) as exc:
            print(f"cell rapid export: {printable(exc)}", file=sys.stderr)
            return ExitCode.BAD_INPUT
        except OSError as exc:
            print(f"cell rapid export: cannot write into {args.dir}: {exc.strerror or exc}", file=sys.stderr)
            return ExitCode.FAULT
        for file in written:
            print(file)
    return ExitCode.OK


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    commands = {"robot-sim": robot_sim_main, "export": rapid_export_main}
    if not argv or argv[0] not in commands:
        print(f"usage: python -m cell.rapid.cli {{{','.join(commands)}}} ARGS...", file=sys.stderr)
        return ExitCode.BAD_INPUT
    return commands[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main())
