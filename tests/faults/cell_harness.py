"""Run the simulated cell through `cell run`, keeping what a test (or bench/soak.py) must look at afterwards.

Nothing is mocked: the robot simulator serves real TCP on loopback and the synthetic D435i delivers
through pyrealsense2. Three things are observed, not replaced:
- the robot simulator outlives the supervisor, as a controller does (the cell's `stop()` is noted,
  the test ends it), so a test can watch the arms after the job: SHUTDOWN, the watchdog; with a
  recording the simulator runs in a process of its own, which the job ends (a test sees what it
  answered, and that it is gone);
- the camera's deliveries are recorded (frame numbers), to compare with the log;
- optionally the tracker is wrapped to raise on one frame, the real tracker underneath.
"""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import cell.assembly
import cell.tracker
from cell.joblog import read_log
from cell.rapid.protocol import CMD_SHUTDOWN, Phase
from cell.rapid.sim_process import SimulatorProcess
from cell.rapid.simulator import RobotSimulator
from faults_helpers import MAIN_JOB, ROOT, Outcome, cell_env


class KeptSimulator(RobotSimulator):
    """The robot simulator, kept running when the cell lets go of it."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.released_by_cell = False

    def stop(self) -> None:
        self.released_by_cell = True

    def end(self) -> None:
        super().stop()

    @property
    def commands(self) -> list[int]:
        """Every command answered (SHUTDOWN included), in order."""
        return [r.command for r in self.replies]

    @property
    def shutdown_received(self) -> bool:
        return CMD_SHUTDOWN in self.commands

    def settled(self, timeout_s: float) -> Phase:
        """Wait until the arms stand still (phase other than MOVING), at most timeout_s; the phase."""
        deadline = time.monotonic() + timeout_s
        while self.arms_moving and time.monotonic() < deadline:
            time.sleep(0.02)
        return self.phase


class WatchedProcess(SimulatorProcess):
    """The robot simulator's process, as the job starts and stops it; what it answered, once stopped."""

    @property
    def shutdown_received(self) -> bool:
        return CMD_SHUTDOWN in (self.commands or [])


@dataclass
class CellRun:
    outcome: Outcome
    log: Path | None
    simulator: KeptSimulator | WatchedProcess | None
    delivered: list[int] = field(default_factory=list)  # camera frame numbers, calibration's included

    @property
    def code(self) -> int:
        return self.outcome.code

    @property
    def message(self) -> str:
        """The operator's line: `cell: STATE: MESSAGE` (stderr when not done, stdout when done)."""
        stream = self.outcome.out if self.code == 0 else self.outcome.err
        lines = [line for line in stream.splitlines() if line.startswith("cell: ")]
        assert len(lines) == 1, (self.outcome.out, self.outcome.err)
        return lines[0]

    def logged_frames(self) -> list[int]:
        return [frame.index for frame in read_log(self.log).frames]


class Cell:
    """One test's (or the soak's) cell: `run(...)` any number of times; `close()` ends the simulators
    and undoes the observation hooks."""

    def __init__(self, tmp_path: Path, calibration: Path):
        self.tmp_path, self.calibration = tmp_path, calibration
        self.simulators: list[KeptSimulator | WatchedProcess] = []
        self.delivered: list[int] = []
        self._undo: list[tuple[object, str, object]] = []
        self._patch(cell.assembly, "RobotSimulator", self._simulator)
        self._patch(cell.assembly, "SimulatorProcess", self._simulator_process)
        real_open_camera = cell.assembly.open_camera

        def open_camera(*args, **kwargs):
            camera = real_open_camera(*args, **kwargs)
            deliver = camera.next_frame

            def next_frame(timeout_s: float = 1.0):
                frame = deliver(timeout_s)
                self.delivered.append(frame.index)
                return frame

            camera.next_frame = next_frame
            return camera

        self._patch(cell.assembly, "open_camera", open_camera)

    def _patch(self, owner, name: str, value) -> None:
        self._undo.append((owner, name, getattr(owner, name)))
        setattr(owner, name, value)

    def _simulator(self, *args, **kwargs) -> KeptSimulator:
        simulator = KeptSimulator(*args, **kwargs)
        self.simulators.append(simulator)
        return simulator

    def _simulator_process(self, *args, **kwargs) -> WatchedProcess:
        process = WatchedProcess(*args, **kwargs)
        self.simulators.append(process)
        return process

    def fail_tracker_at_call(self, call: int, error: Exception) -> None:
        """For the next run: the real tracker, raising `error` on its `call`-th frame (from 1)."""
        real = next((old for owner, name, old in self._undo if owner is cell.tracker and name == "Tracker"),
                    cell.tracker.Tracker)
        calls = [0]

        class FailingTracker(real):
            def track(self, frame, reply):
                calls[0] += 1
                if calls[0] == call:
                    raise error
                return super().track(frame, reply)

        self._patch(cell.tracker, "Tracker", FailingTracker)

    def run(self, *extra, job: Path = MAIN_JOB, duration_s: float | None = 1.2, log_dir: Path | None = None,
            calibration: Path | None = None, **overrides) -> CellRun:
        """`cell run JOB --no-dashboard` with RunOptions `overrides` (robot_faults, camera_faults, ...)."""
        from cell.cli import _parser
        from cell.commands.run import run_main

        log_dir = log_dir or self.tmp_path / "logs"
        argv = ["run", str(job), "--no-dashboard", "--log-dir", str(log_dir), "--calibration",
                str(calibration or self.calibration), *map(str, extra)]
        if duration_s is not None:
            argv += ["--duration", str(duration_s)]
        before_sims, self.delivered = len(self.simulators), []
        out, err = io.StringIO(), io.StringIO()
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = run_main(_parser().parse_args(argv), **overrides)
        finally:
            self._unpatch(cell.tracker)  # a failing tracker is for one run
        outcome = Outcome(code, out.getvalue(), err.getvalue())
        logs = [line[5:] for line in outcome.out.splitlines() if line.startswith("log: ")]
        simulator = self.simulators[-1] if len(self.simulators) > before_sims else None
        return CellRun(outcome, Path(logs[-1]) if logs else None, simulator, list(self.delivered))

    def _unpatch(self, owner=None) -> None:
        keep = []
        for entry in reversed(self._undo):
            if owner is None or entry[0] is owner:
                setattr(entry[0], entry[1], entry[2])
            else:
                keep.append(entry)
        self._undo = list(reversed(keep))

    def end_simulators(self) -> None:
        for simulator in self.simulators:
            if isinstance(simulator, KeptSimulator):
                simulator.end()
        self.simulators.clear()

    def close(self) -> None:
        self.end_simulators()
        self._unpatch()


def start_cell_process(job: Path, log_dir: Path, calibration: Path, robot: tuple[str, int],
                       duration_s: float | None = None, before: str | None = None) -> subprocess.Popen:
    """`cell run` in its own process against a robot at `robot` (host, port), as from a terminal;
    `before`: Python source run in that process first (a fault to inject)."""
    entry = ["-m", "cell.cli"] if before is None else ["-c", f"{before}\nimport sys\nfrom cell.cli import main\n"
                                                             "sys.exit(main())"]
    argv = [sys.executable, *entry, "run", str(job), "--robot", f"{robot[0]}:{robot[1]}", "--no-dashboard",
            "--log-dir", str(log_dir), "--calibration", str(calibration)]
    if duration_s is not None:
        argv += ["--duration", str(duration_s)]
    return subprocess.Popen(argv, cwd=ROOT, env=cell_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def wait_for_log(log_dir: Path, child: subprocess.Popen, timeout_s: float = 60.0) -> Path:
    """The log the process opens (it does once the cell is assembled)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        logs = sorted(log_dir.glob("*.mcap"))
        if logs:
            return logs[0]
        if child.poll() is not None:
            raise AssertionError(f"the cell ended before opening its log: {child.communicate()}")
        time.sleep(0.01)
    raise AssertionError("the cell never opened its log")
