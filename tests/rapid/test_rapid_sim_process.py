"""The robot simulator in a process of its own: the protocol over real loopback TCP, faults, and its end."""

import os
import signal
import socket
import subprocess
import sys

import numpy as np
import pytest

from cell.rapid.client import RobotClient
from cell.rapid.errors import ConnectionLost, Refused
from cell.rapid.protocol import CMD_GRIPPERS, CMD_SHUTDOWN, CMD_START, Phase
from cell.rapid.sim_process import SimulatorProcess
from cell.rapid.simulator import Faults
from cell.rapid.trajectory import Trajectory
from rapid_helpers import MAIN_JOB, ROOT, main_job, wait_until


def _client(address):
    client = RobotClient(*address, connect_timeout_s=5.0, reply_timeout_s=5.0)
    client.connect()
    return client


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    try:  # a zombie still answers signal 0: it is gone once it no longer runs
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_the_process_serves_a_whole_job_to_the_micrometre():
    job = main_job()
    simulator = SimulatorProcess(job).start()
    try:
        assert simulator.alive and simulator.pid != os.getpid()
        client = _client(simulator.address)
        first = client.grippers()
        assert first.phase == Phase.WAITING
        start_right, start_left = Trajectory(job).grip_points_base_m(0.0)
        # the reply is in micrometres: the path's start, to the micrometre
        assert np.allclose(first.right_base_m, start_right, atol=0.6e-6)
        assert np.allclose(first.left_base_m, start_left, atol=0.6e-6)
        assert client.start() == 0
        moving = [client.grippers() for _ in range(20)]
        assert {r.phase for r in moving} == {Phase.MOVING}
        client.shutdown()
    finally:
        simulator.stop()
    assert not simulator.alive
    assert simulator.commands == [CMD_GRIPPERS, CMD_START] + [CMD_GRIPPERS] * 20 + [CMD_SHUTDOWN]
    simulator.stop()  # idempotent


def test_faults_are_injected_in_the_process():
    simulator = SimulatorProcess(main_job(), faults=Faults(refuse_start=True, drop_connection_at_request=3)).start()
    try:
        client = _client(simulator.address)
        with pytest.raises(Refused):
            client.start()  # request 1: the arms never get ready
        assert client.grippers().phase == Phase.WAITING  # request 2
        with pytest.raises(ConnectionLost):
            client.grippers()  # request 3: dropped unanswered
    finally:
        simulator.stop()
    assert simulator.commands == [CMD_START, CMD_GRIPPERS]


def test_a_port_in_use_is_an_oserror_and_no_process_is_left():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        simulator = SimulatorProcess(main_job(), port=taken.getsockname()[1])
        with pytest.raises(OSError, match="cannot listen on 127.0.0.1"):
            simulator.start()
    assert not simulator.alive


_PARENT = """
import sys, time
from cell.job import load_job
from cell.rapid.sim_process import SimulatorProcess
simulator = SimulatorProcess(load_job(sys.argv[1])).start()
print(simulator.pid, simulator.address[1], flush=True)
time.sleep(600)
"""


def test_the_process_ends_when_the_cell_is_killed():
    """Ctrl-C is the cell's to answer (the simulator ignores it); a cell killed without its shutdown
    path (SIGKILL) closes the pipe, and the simulator's process ends too."""
    parent = subprocess.Popen([sys.executable, "-c", _PARENT, str(MAIN_JOB)], cwd=ROOT, stdout=subprocess.PIPE,
                              text=True)
    try:
        child_pid, port = (int(v) for v in parent.stdout.readline().split())
        os.kill(child_pid, signal.SIGINT)
        client = _client(("127.0.0.1", port))  # still serving
        assert client.grippers().phase == Phase.WAITING
        client.close()
        parent.kill()
        parent.wait(timeout=60)
        assert wait_until(lambda: _gone(child_pid), timeout_s=60.0)
        with pytest.raises(ConnectionRefusedError):
            socket.create_connection(("127.0.0.1", port), timeout=5.0).close()
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
