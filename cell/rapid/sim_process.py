"""The robot simulator in a process of its own, as a real controller is another machine.

In the cell's process the simulator's thread competes with the tracking loop for
the interpreter lock: every GRIPPERS request waits for the simulator's thread to
get the lock, answer, and give it back. Here a child process (started with
`spawn`, so it shares no locks or threads with the cell) runs `RobotSimulator`
on loopback and reports its address through a pipe. The child ends with the job
on every path: `stop()` asks it to, and a cell that dies without asking (SIGKILL)
closes the pipe, which the child takes as the end too. Ctrl-C and SIGTERM are the
job's to handle: the job stops through its shutdown path and then stops the child.
"""

from __future__ import annotations

import multiprocessing
from multiprocessing.connection import Connection

from cell.job import Job
from cell.rapid.simulator import Faults, RobotSimulator
from cell.signals import ignore_stop_signals

#: How long a child may take to import the simulator and listen (a loaded machine is slow to spawn Python).
_START_TIMEOUT_S = 60.0
#: How long a child may take to close its sockets once asked.
_STOP_TIMEOUT_S = 10.0


class SimulatorProcess:
    """`SimulatorProcess(job, faults=...).start()`: a `RobotSimulator` serving (host, port) from a child process.

    After `stop()`, `commands` lists every command the simulator answered, in order.
    """

    def __init__(self, job: Job, host: str = "127.0.0.1", port: int = 0, faults: Faults = Faults()):
        self._args = (job, host, port, faults)
        self._conn: Connection | None = None
        self._process = None
        self.address: tuple[str, int] | None = None
        self.commands: list[int] | None = None  # known once stopped

    def start(self) -> "SimulatorProcess":
        if self._process is not None:
            raise RuntimeError("the robot simulator process is already started")
        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe(duplex=True)
        self._process = context.Process(target=_serve, args=(child, *self._args), name="cell robot-sim", daemon=True)
        self._process.start()
        child.close()
        try:
            if not self._conn.poll(_START_TIMEOUT_S):
                raise RuntimeError(f"the robot simulator process did not listen within {_START_TIMEOUT_S:.0f} s")
            ok, value = self._conn.recv()
        except (EOFError, OSError):
            ok, value = False, f"the robot simulator process ended before listening (exit {self._process.exitcode})"
        except BaseException:
            self.stop()
            raise
        if not ok:
            self.stop()
            raise OSError(value)
        self.address = value
        return self

    @property
    def alive(self) -> bool:
        return self._process is not None and self._process.is_alive()

    @property
    def pid(self) -> int | None:
        return None if self._process is None else self._process.pid

    def stop(self) -> None:
        """Ask the child to close its sockets and end; killed if it does not (idempotent)."""
        if self._process is None or self._conn is None:
            return
        try:
            self._conn.send(None)
            if self._conn.poll(_STOP_TIMEOUT_S):
                self.commands = self._conn.recv()
        except (EOFError, OSError):
            pass  # the child is gone already
        self._process.join(timeout=_STOP_TIMEOUT_S)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._conn.close()
        self._conn = None


def _serve(conn: Connection, job: Job, host: str, port: int, faults: Faults) -> None:
    ignore_stop_signals()
    simulator = RobotSimulator(job, host=host, port=port, faults=faults)
    try:
        simulator.start()
    except OSError as exc:
        conn.send((False, f"the robot simulator cannot listen on {host}:{port}: {exc.strerror or exc}"))
        return
    try:
        conn.send((True, simulator.address))
        try:
            conn.recv()  # None from stop(), or EOF when the cell is gone
        except (EOFError, OSError):
            return
    finally:
        simulator.stop()
    try:
        conn.send([reply.command for reply in simulator.replies])
    except OSError:
        pass
