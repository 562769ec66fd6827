"""A simulated YuMi controller: the robot side of the RAPID link over real TCP.

`RobotSimulator` runs, in one background thread, what the socket task in
RAPID/T_SOCKET does on the controller, state for state: keep one listening socket
and accept one client at a time (only the configured supervisor address; any other
is closed unanswered), read requests of exactly 4 bytes, answer GRIPPERS with
CRobT + grip offsets in micrometres (in phase STOPPED its status says what stopped
the arms) and ORIENTATIONS with the same CRobT's quaternions, release the motion on
START, and stop the arms (phase STOPPED) on a watchdog timeout, a lost connection,
SHUTDOWN while they are moving, no client for the watchdog time while they are
released, or the socket task starting while they are released. Before START a client
silent for `robot.idle_timeout_s` is dropped. After SHUTDOWN it waits (bounded) for the
client to close, then serves the next one.
The arms follow `Trajectory(job)`; `true_grip_poses_base` adds the residual error
the reported positions do not contain, which is what a synthetic camera renders.

What an operator does at the controller: `restart_arms` (restart both arm programs
from main, for the next job) and `restart_socket_task` (the socket task restarted,
as on a warm restart). `Faults` switches on one misbehaviour each, for the
supervisor's fault paths. Request numbers count every request received since
`start()`, over all connections, from 1.

One difference from the controller, invisible to a client: an emergency stop is
reported at once, where the socket task notices a stopped arm task within about
a second (its sampling window, RAPID/T_SOCKET/CellSocket.sys).
"""

from __future__ import annotations

import socket
import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from cell.job import Job
from cell.rapid.arms import SimulatedArms
from cell.rapid.protocol import (CMD_GRIPPERS, CMD_ORIENTATIONS, CMD_SHUTDOWN, CMD_START, FIELD, REQUEST_BYTES,
                                 SHUTDOWN_CLOSE_WAIT_S, STATUS_NOT_READY, STATUS_OK, STATUS_UNKNOWN_COMMAND, Phase,
                                 Reply, command_name, mm_to_um, pack_reply, quaternion_to_fields)
from cell.rapid.residual import ResidualError
from cell.rapid.trajectory import Trajectory

#: a socket call never blocks longer than this once stop() is requested (s)
_JOIN_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class Faults:
    """Misbehaviours to inject; the default is a healthy robot.

    Request numbers start at 1 and count all requests received since start().
    """

    drop_connection_at_request: int | None = None  # close the socket instead of answering
    drop_connection_at_command: int | None = None  # ... or instead of answering this command (SHUTDOWN: 9)
    delay_reply_s: float = 0.0  # hold every reply this long ...
    delay_from_request: int = 1  # ... from this request on
    wrong_echo_at_request: int | None = None  # answer with another command's code as echo
    short_reply_at_request: int | None = None  # send half of the reply, then close
    refuse_start: bool = False  # the arms never get ready: START answers -1
    negative_status_at_request: int | None = None  # answer -1 (refused) without payload
    stop_arms_at_s: float | None = None  # both arm tasks stop executing (emergency stop) at this path time (s)
    arm_error_at_s: float | None = None  # a motion error in one arm task at this path time (s) ...
    arm_error_arm: str = "left"  # ... in this arm: its ERROR handler stops both arms
    refuse_connections: bool = False  # nothing listens: connecting is refused
    # the lost-connection handling fails to stop the arms: only the accept watchdog is left
    keep_path_on_lost_connection: bool = False
    # a controller on protocol version 1: ORIENTATIONS is an unknown command (status -2)
    version_1: bool = False


@dataclass(frozen=True, slots=True)
class SentReply:
    """One reply as it left the simulator (what a client must receive, to the micrometre)."""

    request: int  # request number (from 1)
    t_monotonic_s: float  # the simulator clock when the reply was built
    command: int  # the command received
    reply: Reply  # echo, status, payload as sent
    path_time_s: float  # where along the path the arms were


class _Closed(Exception):
    """The client closed its side."""


class RobotSimulator:
    """The controller's socket task and arms, served on (host, port); port 0 = ephemeral."""

    def __init__(self, job: Job, host: str = "127.0.0.1", port: int = 0, faults: Faults = Faults(),
                 seed: int | None = None, clock: Callable[[], float] = time.monotonic,
                 on_event: Callable[[float, str], None] | None = None):
        self.job = job
        self.faults = faults
        self._host, self._port = host, port
        self._clock = clock
        self._on_event = on_event
        self._watchdog_s = job.robot.watchdog_s
        self._idle_s = job.robot.idle_timeout_s
        self._supervisor = job.robot.supervisor_address
        self.trajectory = Trajectory(job)
        self.residual = ResidualError(job.scene.seed if seed is None else seed, job.scene.robot_error_mm)
        self._lock = threading.Lock()
        self._events: list[tuple[float, str]] = []
        arm_error = None if faults.arm_error_at_s is None else (faults.arm_error_arm, faults.arm_error_at_s)
        self._arms = SimulatedArms(self.trajectory, self._event, faults.stop_arms_at_s, ready=not faults.refuse_start,
                                   arm_error=arm_error)
        self._replies: list[SentReply] = []
        self._received = 0
        self._sampled_s: float | None = None
        self._clients_served = 0
        self._shutdowns = 0
        self._shutdown_done = threading.Condition()
        self._task_restart = threading.Event()
        self._listener: socket.socket | None = None
        self._client: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()

    # -- lifecycle -------------------------------------------------------------------

    def start(self) -> "RobotSimulator":
        if self._listener is not None:
            raise RuntimeError("the robot simulator is already started")
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            listener.bind((self._host, self._port))
        except OSError:
            listener.close()
            raise
        self._listener = listener
        self._host, self._port = listener.getsockname()[:2]
        if self.faults.refuse_connections:
            self._event(self._clock(), f"bound to {self._host}:{self._port} but refusing connections (fault)")
            return self
        # backlog 1: a second client waits in the kernel's queue, unserved, as on the controller
        listener.listen(1)
        self._event(self._clock(), f"listening on {self._host}:{self._port}; serving only {self._supervisor}")
        self._thread = threading.Thread(target=self._run, name=f"robot-sim:{self._port}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Close every socket and end the server thread (idempotent)."""
        self._stopping.set()
        for sock in (self._client, self._listener):
            _hang_up(sock)
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(_JOIN_TIMEOUT_S)
        if self._listener is not None:
            self._listener.close()

    def __enter__(self) -> "RobotSimulator":
        return self.start() if self._listener is None else self

    def __exit__(self, *exc) -> None:
        self.stop()

    def wait_closed(self, timeout_s: float | None = None) -> bool:
        """Block until the server has ended (after stop()); True if it has."""
        if self._thread is None:
            return True
        self._thread.join(timeout_s)
        return not self._thread.is_alive()

    def wait_shutdown(self, timeout_s: float | None = None, count: int = 1) -> bool:
        """Block until `count` SHUTDOWNs have been answered and their clients closed; True if so."""
        with self._shutdown_done:
            return self._shutdown_done.wait_for(lambda: self._shutdowns >= count, timeout_s)

    # -- what an operator does at the controller -------------------------------------

    def restart_arms(self) -> None:
        """Restart both arm programs from main (PP to Main, Start): the next job can begin."""
        with self._lock:
            self._arms.restart(self._clock())

    def restart_socket_task(self) -> None:
        """The socket task restarts (a warm restart): its client is cut without the lost-connection
        handling, and the task's start stops arms it finds released."""
        self._task_restart.set()
        _hang_up(self._client)

    # -- what a test or the synthetic camera looks at --------------------------------

    @property
    def address(self) -> tuple[str, int]:
        return self._host, self._port

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    @property
    def phase(self) -> Phase:
        with self._lock:
            return self._arms.phase(self._clock())

    @property
    def arms_moving(self) -> bool:
        with self._lock:
            return self._arms.moving(self._clock())

    def path_time_s(self) -> float:
        with self._lock:
            return self._arms.path_time_s(self._clock())

    @property
    def requests_received(self) -> int:
        return self._received

    @property
    def clients_served(self) -> int:
        return self._clients_served

    @property
    def replies(self) -> tuple[SentReply, ...]:
        with self._lock:
            return tuple(self._replies)

    @property
    def events(self) -> list[tuple[float, str]]:
        with self._lock:
            return list(self._events)

    def reported_grip_points_base_m(self, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """What GRIPPERS reports (CRobT + offsets), right and left, metres; t = path time."""
        return self.trajectory.grip_points_base_m(self.path_time_s() if t is None else t)

    def true_grip_poses_base(self, t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The true DLO clamp poses (4x4, grip frame -> base, metres) at path time t (None = now).

        TCP + grip offset + the residual error, in position and orientation: the
        pose a camera would see, which the robot's own report does not know.
        """
        t_s = self.path_time_s() if t is None else t
        tcp = self.trajectory.tcp_poses_base(t_s)
        points_m = (self.trajectory.grip_points_mm(t_s) + self.residual.offset_mm(t_s)) / 1000.0
        tilts = self.residual.tilts()
        poses = []
        for a in range(2):
            pose = tcp[a].copy()
            pose[:3, :3] = tcp[a][:3, :3] @ tilts[a]
            pose[:3, 3] = points_m[a]
            poses.append(pose)
        return poses[0], poses[1]

    # -- the socket task ---------------------------------------------------------------

    def _event(self, when: float, text: str) -> None:
        # called with or without the lock held; list.append is atomic under the GIL
        self._events.append((when, text))
        if self._on_event is not None:
            self._on_event(when, text)

    def _run(self) -> None:
        try:
            self._start_watching()
            while not self._stopping.is_set():
                if self._task_restart.is_set():
                    self._task_restart.clear()
                    self._event(self._clock(), "socket task restarted")
                    self._start_watching()
                client = self._accept()
                if client is not None:
                    self._serve(client)
        finally:
            if self._listener is not None:
                self._listener.close()
            self._event(self._clock(), "listening socket closed")

    def _start_watching(self) -> None:
        # nobody watches released arms until a supervisor connects again
        self._stop_if_moving("the socket task started while the arms were released")

    def _watch_arms(self) -> None:
        with self._lock:
            self._arms.resume_if_cleared(self._clock())

    def _accept(self) -> socket.socket | None:
        """The next supervisor, or None after a watchdog's worth of waiting (or on stop())."""
        self._watch_arms()
        self._listener.settimeout(self._watchdog_s)  # type: ignore[union-attr]
        try:
            client, peer = self._listener.accept()  # type: ignore[union-attr]
        except socket.timeout:
            self._stop_if_moving("watchdog: the arms were released with no supervisor connected")
            return None
        except OSError:
            self._stopping.set()
            return None
        client.settimeout(None)
        if self._stopping.is_set():
            client.close()
            return None
        if peer[0] == self._supervisor:
            self._event(self._clock(), f"supervisor {peer[0]}:{peer[1]} connected")
            self._clients_served += 1
            return client
        self._event(self._clock(), f"refused a connection from {peer[0]}:{peer[1]}: only {self._supervisor} "
                                   f"is served (closed unanswered)")
        client.close()
        return None

    def _serve(self, client: socket.socket) -> None:
        # no TCP_NODELAY: RAPID's socket instructions cannot set it, and each reply is one send anyway
        self._client = client
        self._sampled_s = None  # the path time of this connection's last GRIPPERS sample
        try:
            while not self._stopping.is_set():
                released = self._arms.released
                try:
                    command = _receive_request(client, self._watchdog_s if released else self._idle_s)
                except socket.timeout:
                    if released:
                        self._lost(f"watchdog: no request within {self._watchdog_s:.1f} s")
                    else:
                        self._event(self._clock(), f"no request for {self._idle_s:.1f} s before START: "
                                                   f"the client is taken for gone and dropped")
                    return
                except (_Closed, OSError):
                    if not self._task_restart.is_set():
                        self._lost("connection lost")
                    return
                self._received += 1
                self._watch_arms()
                if not self._answer(client, command, self._received):
                    return
        finally:
            self._client = None
            client.close()

    def _lost(self, reason: str) -> None:
        if self.faults.keep_path_on_lost_connection:
            self._event(self._clock(), f"{reason} (fault: the arms are not stopped)")
            return
        self._stop_if_moving(reason, always_tell=True)

    def _stop_if_moving(self, reason: str, always_tell: bool = False) -> None:
        with self._lock:
            now = self._clock()
            if always_tell:
                self._event(now, reason)
            self._arms.stop(now, reason)

    def _after_shutdown(self, client: socket.socket) -> None:
        """Let the client close first (bounded), so the reply is not cut by our close."""
        try:
            client.settimeout(SHUTDOWN_CLOSE_WAIT_S)
            while client.recv(REQUEST_BYTES):
                pass
        except OSError:
            pass
        with self._shutdown_done:
            self._shutdowns += 1
            self._shutdown_done.notify_all()
        self._event(self._clock(), "SHUTDOWN done: client closed, listening for the next one")

    def _answer(self, client: socket.socket, command: int, n: int) -> bool:
        """Answer request n; False when the connection is to be closed."""
        faults = self.faults
        if faults.drop_connection_at_request == n or faults.drop_connection_at_command == command:
            self._lost(f"fault: dropped the connection at request {n} ({command_name(command)})")
            return False
        if faults.delay_reply_s > 0 and n >= faults.delay_from_request:
            if self._stopping.wait(faults.delay_reply_s):
                return False
        with self._lock:
            now = self._clock()
            status, payload, keep_open = self._handle(command, n, now)
            path_s = self._arms.path_time_s(now)
        echo = command
        if faults.wrong_echo_at_request == n:
            echo = CMD_START if command != CMD_START else CMD_GRIPPERS
        data = pack_reply(echo, status, payload)
        if faults.short_reply_at_request == n:
            _send(client, data[: len(data) // 2])
            self._lost(f"fault: sent {len(data) // 2} of {len(data)} bytes of the reply to request {n}, then closed")
            return False
        if not _send(client, data):
            self._lost(f"connection lost while answering {command_name(command)}")
            return False
        with self._lock:
            self._replies.append(SentReply(n, now, command, Reply(echo, status, payload), path_s))
        if command == CMD_SHUTDOWN and status >= 0:
            self._after_shutdown(client)
        return keep_open

    def _handle(self, command: int, n: int, now: float) -> tuple[int, tuple[int, ...], bool]:
        """(status, payload, keep the connection open) for one request, under the lock."""
        if self.faults.negative_status_at_request == n:
            self._event(now, f"fault: refused request {n} ({command_name(command)}) with status {STATUS_NOT_READY}")
            return STATUS_NOT_READY, (), True
        if command == CMD_GRIPPERS:
            phase = self._arms.phase(now)
            self._sampled_s = self._arms.path_time_s(now)
            grip_mm = self.trajectory.grip_points_mm(self._sampled_s)
            payload = tuple(mm_to_um(v) for v in grip_mm.reshape(-1)) + (int(phase),)
            return self._arms.stop_cause(now), payload, True
        if command == CMD_ORIENTATIONS and not self.faults.version_1:
            # the robtargets of the last GRIPPERS, as CellSocket.sys keeps them: a pose from one instant
            sampled_s = self._arms.path_time_s(now) if self._sampled_s is None else self._sampled_s
            quaternions = self.trajectory.tcp_orientations(sampled_s)
            return STATUS_OK, quaternion_to_fields(quaternions[0]) + quaternion_to_fields(quaternions[1]), True
        if command == CMD_START:
            status = self._arms.release(now)
            if status == STATUS_NOT_READY:
                self._event(now, f"START refused: the arms are not ready (phase {self._arms.phase(now).name})")
            return status, (), True
        if command == CMD_SHUTDOWN:
            self._event(now, "SHUTDOWN: the client is closed once it has closed its side")
            self._arms.stop(now, "SHUTDOWN while moving")
            return STATUS_OK, (), False
        self._event(now, f"unknown {command_name(command)}: status {STATUS_UNKNOWN_COMMAND}")
        return STATUS_UNKNOWN_COMMAND, (), True


def _receive_request(client: socket.socket, timeout_s: float | None) -> int:
    """Exactly one 4-byte request within timeout_s (None: wait as long as it takes)."""
    if client.gettimeout() != timeout_s:
        client.settimeout(timeout_s)
    data = client.recv(REQUEST_BYTES)
    if len(data) == REQUEST_BYTES:
        return FIELD.unpack(data)[0]
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while True:
        if not data or len(data) == REQUEST_BYTES:
            break
        if deadline is not None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise socket.timeout("request incomplete")
            client.settimeout(remaining)
        more = client.recv(REQUEST_BYTES - len(data))
        if not more:
            break
        data += more
    if len(data) != REQUEST_BYTES:
        raise _Closed()
    return FIELD.unpack(data)[0]


def _send(client: socket.socket, data: bytes) -> bool:
    try:
        client.sendall(data)
        return True
    except OSError:
        return False


def _hang_up(sock: socket.socket | None) -> None:
    """Wake a thread blocked in accept/recv on `sock` (shutdown does, close does not)."""
    if sock is None:
        return
    try:
        sock.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
