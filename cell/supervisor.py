"""The supervisor: one state machine that owns the order of things in the cell.

States are named after what the cell is doing. Work happens in `run()`, outside
the machine's callbacks, so an exception is never swallowed by `transitions`;
the machine only enforces the order (`auto_transitions=False`: a trigger that
is not allowed in the current state raises) and reports every change to the log
and the dashboard. Every path, faults and interrupts included, goes through
`shutting_down`, which sends SHUTDOWN while the socket is usable, stops the
camera and seals the log.

Signals: `request_stop` (which `cell.signals` calls on SIGINT and SIGTERM) only
sets a flag; the loops check it between blocking calls, whose timeouts bound the
reaction time (reply timeout, frame timeout). No KeyboardInterrupt is ever raised
inside a half-finished write.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Protocol

from transitions import Machine

from cell.camera.source import RecordingEnded
from cell.exit_codes import ExitCode
from cell.rapid.protocol import check_ready_for_new_job, stop_cause_text
from cell.values import Calibration, Frame, GripperReply, Shape

#: a tracker whose kernels took longer than this to make ready says why (a first run compiles them)
SLOW_TRACKER_START_S = 2.0

STATES = [
    "idle",
    "configuring_camera",
    "calibrating",
    "connecting",
    "starting",
    "tracking",
    "holding",
    "shutting_down",
    "done",
    "faulted",
    "interrupted",
]
FINAL_STATES = ("done", "faulted", "interrupted")
_WORKING = ["configuring_camera", "calibrating", "connecting", "starting", "tracking", "holding"]

TRANSITIONS = [
    {"trigger": "begin", "source": "idle", "dest": "configuring_camera"},
    {"trigger": "camera_ready", "source": "configuring_camera", "dest": "calibrating"},
    {"trigger": "calibrated", "source": "calibrating", "dest": "connecting"},
    {"trigger": "connected", "source": "connecting", "dest": "starting"},
    {"trigger": "released", "source": "starting", "dest": "tracking"},
    {"trigger": "path_finished", "source": "tracking", "dest": "holding"},
    {"trigger": "hold_elapsed", "source": "holding", "dest": "shutting_down"},
    {"trigger": "time_limit", "source": ["tracking", "holding"], "dest": "shutting_down"},
    {"trigger": "recording_ended", "source": ["tracking", "holding"], "dest": "shutting_down"},
    {"trigger": "fault", "source": ["idle"] + _WORKING, "dest": "shutting_down"},
    {"trigger": "interrupt", "source": ["idle"] + _WORKING, "dest": "shutting_down"},
    {"trigger": "finish", "source": "shutting_down", "dest": "interrupted", "conditions": "was_interrupted"},
    {"trigger": "finish", "source": "shutting_down", "dest": "faulted", "conditions": "has_fault"},
    {"trigger": "finish", "source": "shutting_down", "dest": "done"},
]


#: frames (and replies) the rolling statistics cover
_WINDOW = 600


class Interrupted(Exception):
    """The operator (SIGINT) or the system (SIGTERM) asked the job to stop."""


class RobotStopped(Exception):
    """The robot reported phase 3: it stopped the arms by itself."""

    component = "robot"  # what the operator's fault sentence names


class TrackerFailed(Exception):
    """The tracker raised on a frame; the job cannot trust its output any more."""

    component = "tracker"  # what the operator's fault sentence names


class Camera(Protocol):
    description: str
    frames_dropped: int

    def start(self) -> None: ...
    def next_frame(self, timeout_s: float) -> Frame: ...
    def stop(self) -> None: ...


class Robot(Protocol):
    usable: bool
    answers_orientations: bool | None  # None: not asked (the job's grip fixes no DLO direction)

    def connect(self) -> None: ...
    def start(self) -> int: ...
    def grippers(self) -> GripperReply: ...
    def shutdown(self) -> None: ...
    def close(self) -> None: ...


class Log(Protocol):
    path: object

    def write_calibration(self, calibration: Calibration) -> None: ...
    def write_frame(self, frame: Frame) -> None: ...
    def write_gripper(self, reply: GripperReply) -> None: ...
    def write_shape(self, shape: Shape) -> None: ...
    def write_transition(self, source: str, dest: str, trigger: str) -> None: ...
    def write_event(self, level: str, text: str) -> None: ...
    def flush(self, wait: bool = False) -> None: ...
    def seal(self, outcome: str, exit_code: int) -> None: ...


@dataclass
class CellParts:
    """What one job runs on, real or simulated; built by `cell.assembly`."""

    camera: Camera
    robot: Robot
    robot_address: str
    log: Log
    #: runs the calibration policy (reuse the stored file or calibrate) on the live camera
    calibrate: Callable[[Camera], Calibration]
    #: builds the per-frame tracker for a calibration: (frame, reply) -> Shape
    make_tracker: Callable[[Calibration], Callable[[Frame, GripperReply], Shape]]
    #: makes the tracker's compiled kernels ready, before the camera streams (seconds on a machine's first run)
    prepare_tracker: Callable[[], None] = lambda: None
    #: extra records for a frame (the simulated cell's ground truth), or None
    frame_extras: Callable[[Frame], None] | None = None
    #: told every gripper reply (the synthetic scene following an external robot), or None
    on_reply: Callable[[GripperReply], None] | None = None
    #: stops whatever the parts started (simulators), after the supervisor is done
    close: Callable[[], None] = lambda: None


@dataclass
class RunResult:
    state: str
    exit_code: int
    message: str
    log_path: str
    frames: int
    #: the log's final hash-chain digest (compare with `cell audit`); None if it was not sealed
    log_digest: str | None = None


@dataclass
class Telemetry:
    """What the supervisor knows of the job so far; read by the snapshot builder."""

    started_monotonic_s: float = field(default_factory=time.monotonic)
    state_path: list[str] = field(default_factory=lambda: ["idle"])
    frames: int = 0
    last_reply: GripperReply | None = None
    last_shape: Shape | None = None
    status_counts: dict[str, int] = field(default_factory=lambda: {"tracked": 0, "degraded": 0, "lost": 0})
    # bounded: the dashboard's statistics cover the recent past, and a long job must not grow
    rtt_ms: deque = field(default_factory=lambda: deque(maxlen=_WINDOW))
    latency_ms: deque = field(default_factory=lambda: deque(maxlen=_WINDOW))
    frame_times_s: deque = field(default_factory=lambda: deque(maxlen=_WINDOW))
    events: deque = field(default_factory=lambda: deque(maxlen=50))
    requests: int = 0


class Supervisor:
    """Runs one job: `Supervisor(job, parts).run()` -> RunResult. Call once."""

    def __init__(self, job, parts: CellParts, *, duration_s: float | None = None,
                 on_change: Callable[["Supervisor"], None] | None = None,
                 clock: Callable[[], float] = time.monotonic):
        self.job = job
        self.parts = parts
        self.duration_s = duration_s
        self.on_change = on_change or (lambda _s: None)
        self.clock = clock
        self.telemetry = Telemetry(started_monotonic_s=clock())
        self.fault_message: str | None = None
        self.interrupt_reason: str | None = None
        self.stop_reason: str | None = None
        self.calibration: Calibration | None = None
        self.log_digest: str | None = None
        self._signal_reason: str | None = None
        self.machine = Machine(model=self, states=STATES, transitions=TRANSITIONS, initial="idle",
                               auto_transitions=False, after_state_change="_record_transition",
                               send_event=True)

    # -- conditions and callbacks of the machine -------------------------------------------
    def was_interrupted(self, _event=None) -> bool:
        return self.interrupt_reason is not None

    def has_fault(self, _event=None) -> bool:
        return self.fault_message is not None

    def _record_transition(self, event) -> None:
        source, dest = event.transition.source, event.transition.dest
        self.telemetry.state_path.append(dest)
        try:
            self.parts.log.write_transition(source, dest, event.event.name)
        except Exception as exc:  # the log may be the fault; the machine must still move
            self._note("error", f"could not log transition {source} -> {dest}: {exc}", log=False)
        self.on_change(self)

    # -- signals ----------------------------------------------------------------------------
    def request_stop(self, reason: str) -> None:
        """Ask the running job to stop as soon as the current blocking call returns."""
        self._signal_reason = reason

    def _check_interrupt(self) -> None:
        if self._signal_reason is not None:
            raise Interrupted(self._signal_reason)

    # -- the job ----------------------------------------------------------------------------
    def run(self) -> RunResult:
        try:
            try:
                self._work()
            except Interrupted as exc:
                self.interrupt_reason = f"stopped by {exc}"
                self._note("warning", f"{self.interrupt_reason} in state {self.state}")
                self.interrupt()
            except Exception as exc:  # every fault takes the one shutdown path
                self.fault_message = describe_fault(exc, self.state, self.telemetry.frames)
                self._note("error", self.fault_message)
                self.fault()
            self._shut_down()
        finally:
            self.parts.close()
        return self._result()

    def _work(self) -> None:
        parts = self.parts
        self.begin()
        self._prepare_tracker()  # before the camera streams: it would count every frame of a compile as dropped
        parts.camera.start()
        self._check_interrupt()
        self.camera_ready()
        self.calibration = parts.calibrate(parts.camera)
        parts.log.write_calibration(self.calibration)
        track = parts.make_tracker(self.calibration)
        self._check_interrupt()
        self.calibrated()
        parts.robot.connect()
        first = parts.robot.grippers()  # optional before START: proves the link and the arms
        self._on_reply(first, frame=False)
        check_ready_for_new_job(first.phase, first.status, parts.robot_address)  # not a previous job's arms
        self._note("info", f"robot link up: grippers at right {_mm(first.right_base_m)}, left "
                           f"{_mm(first.left_base_m)} mm, round trip {first.rtt_ms:.2f} ms")
        self._note("info", _directions_note(parts.robot.answers_orientations))
        self._check_interrupt()
        self.connected()
        status = parts.robot.start()
        self._note("info", "motion released" if status == 0 else f"START answered status {status} (already released)")
        self.released()
        self._track(track)

    def _prepare_tracker(self) -> None:
        since = self.clock()
        self.parts.prepare_tracker()
        took_s = self.clock() - since
        if took_s > SLOW_TRACKER_START_S:
            self._note("info", f"tracker ready in {took_s:.1f} s (its compiled kernels: compiled on a first run "
                               f"on this machine, then loaded from Numba's cache)")

    def _track(self, track) -> None:
        parts, timeout_s = self.parts, self.job.camera.frame_timeout_s
        tracking_since = self.clock()
        hold_until = None
        while True:
            self._check_interrupt()
            try:
                frame = parts.camera.next_frame(timeout_s)
            except RecordingEnded as ended:
                self.stop_reason = f"recording ended after {self.telemetry.frames} frames{ended.detail}"
                self._note("info", self.stop_reason)
                self.recording_ended()
                return
            parts.log.write_frame(frame)
            if parts.frame_extras is not None:
                parts.frame_extras(frame)
            reply = parts.robot.grippers()
            self._on_reply(reply)
            try:
                shape = track(frame, reply)
            except Exception as exc:
                raise TrackerFailed(f"{type(exc).__name__}: {exc}") from exc
            parts.log.write_shape(shape)
            parts.log.flush()
            self._on_shape(shape)
            if reply.phase == 3:
                cause = stop_cause_text(reply.status)
                raise RobotStopped("the robot reported phase 3: " + (
                    f"{cause}; both arms stopped (the controller's event log says why)" if cause else
                    "it stopped the arms by itself (watchdog, error or stop request)"))
            now = self.clock()
            if self.state == "tracking" and reply.phase == 2:
                self.path_finished()
                hold_until = now + self.job.motion.hold_s
                self._note("info", f"path finished; holding for {self.job.motion.hold_s:g} s")
            if hold_until is not None and now >= hold_until:
                self.hold_elapsed()
                return
            if self.duration_s is not None and now - tracking_since >= self.duration_s:
                self.stop_reason = f"stopped after --duration {self.duration_s:g} s"
                self._note("info", self.stop_reason)
                self.time_limit()
                return

    def _shut_down(self) -> None:
        """The one cleanup path. Each step runs even when an earlier one fails."""
        robot, log = self.parts.robot, self.parts.log
        if getattr(robot, "usable", False):
            try:
                robot.shutdown()
                self._note("info", "SHUTDOWN sent; the arms stay where they are")
            except Exception as exc:
                self._note("error", f"SHUTDOWN could not be sent: {exc}")
                if self.fault_message is None:
                    # the robot did not confirm the end of the job: the operator must look at the arms
                    self.fault_message = describe_fault(exc, self.state, self.telemetry.frames)
        else:
            self._note("warning", "robot link not usable: SHUTDOWN not sent (the robot's watchdog "
                                  "stops the arms)")
        # what the log holds reaches the operating system before the camera's native teardown, which
        # can take the process down (librealsense's playback once did, in a thread of its own): the
        # frames and the SHUTDOWN then survive it, and only the seal is missing
        for step, action in (("close robot link", robot.close),
                             ("hand the log to the operating system", lambda: log.flush(wait=True)),
                             ("stop camera", self.parts.camera.stop)):
            try:
                action()
            except Exception as exc:
                self._note("error", f"could not {step}: {exc}")
        self.finish()
        try:
            self.log_digest = log.seal(self.state, self._exit_code())
        except Exception as exc:
            self._note("error", f"could not seal the log: {exc}", log=False)
            if self.fault_message is None:
                self.fault_message = f"the log could not be sealed: {exc}"

    # -- bookkeeping ------------------------------------------------------------------------
    def _on_reply(self, reply: GripperReply, *, frame: bool = True) -> None:
        """`frame`: the reply belongs to the frame just logged (else it is logged as an event)."""
        tel = self.telemetry
        tel.last_reply = reply
        tel.requests += 1
        tel.rtt_ms.append(reply.rtt_ms)
        if frame:
            self.parts.log.write_gripper(reply)
        if self.parts.on_reply is not None:
            self.parts.on_reply(reply)

    def _on_shape(self, shape: Shape) -> None:
        tel = self.telemetry
        tel.frames += 1
        tel.last_shape = shape
        tel.status_counts[shape.status] = tel.status_counts.get(shape.status, 0) + 1
        tel.latency_ms.append(sum(shape.latency_ms.values()))
        tel.frame_times_s.append(self.clock())
        self.on_change(self)

    def _note(self, level: str, text: str, *, log: bool = True) -> None:
        self.telemetry.events.append((self.clock() - self.telemetry.started_monotonic_s, level, text))
        if log:
            try:
                self.parts.log.write_event(level, text)
            except Exception:
                pass  # the log itself failed; the event stays in telemetry for the operator
        self.on_change(self)

    def _exit_code(self) -> int:
        return int({"done": ExitCode.OK, "interrupted": ExitCode.INTERRUPTED}.get(self.state, ExitCode.FAULT))

    def _result(self) -> RunResult:
        if self.state == "done":
            message = self.stop_reason or "job finished: path done and hold time elapsed"
        elif self.state == "interrupted":
            message = self.interrupt_reason or "interrupted"
        else:
            message = self.fault_message or "faulted"
        return RunResult(self.state, self._exit_code(), message, str(self.parts.log.path),
                         self.telemetry.frames, self.log_digest)


def _mm(point_m) -> str:
    return "(" + ", ".join(f"{v * 1000:.1f}" for v in point_m) + ")"


def describe_fault(exc: BaseException, state: str, frames: int) -> str:
    """One sentence for the operator: what failed, where the cell was, how far it got.

    The cell's errors carry their `component`; anything else (an OSError, a library's
    error) is named by its type.
    """
    kind = getattr(exc, "component", None) or type(exc).__name__
    return f"{kind}: {exc} (while {state.replace('_', ' ')}, after {frames} tracked frames)"


def mermaid() -> str:
    """The machine as a Mermaid state diagram (`cell states`)."""
    lines = ["stateDiagram-v2", "    [*] --> idle"]
    for t in TRANSITIONS:
        sources = t["source"] if isinstance(t["source"], list) else [t["source"]]
        label = t["trigger"] + (f" [{t['conditions']}]" if "conditions" in t else "")
        for source in sources:
            lines.append(f"    {source} --> {t['dest']}: {label}")
    lines += [f"    {s} --> [*]" for s in FINAL_STATES]
    return "\n".join(lines)


def _directions_note(answers_orientations: bool | None) -> str:
    """What the link gives the tracker of the DLO's direction at the grips, in words."""
    if answers_orientations:
        return "robot reports the grippers' orientations: the tracker gets the DLO's direction at both grips"
    if answers_orientations is False:
        return ("robot answers no ORIENTATIONS (RAPID link protocol version 1): the tracker gets the grip points "
                "only; load this version's RAPID/T_SOCKET/CellSocket.sys for the DLO's direction at the grips")
    return "the job's grip_offsets fix no DLO direction at the grips: the tracker gets the grip points only"
