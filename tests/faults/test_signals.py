"""Ctrl-C, SIGTERM and SIGKILL of `cell run`, as an operator's terminal or the system sends them, at moments
drawn with a fixed seed. The robot is a simulator in this process (`--robot 127.0.0.1:PORT`), so it
outlives the killed cell and tells what it received and where its arms ended."""

from __future__ import annotations

import os
import random
import signal
import time
from pathlib import Path

import pytest

import cell.commands.run as run_module
from cell.job import load_job
from cell.joblog import read_log
from cell.joblog.audit import audit
from cell.rapid.protocol import CMD_GRIPPERS, CMD_START, Phase
from cell.rapid.simulator import RobotSimulator
from cell_harness import start_cell_process, wait_for_log
from faults_helpers import MAIN_JOB, Outcome, cli

#: moments after the job's log appears (the cell is assembled), seconds; a job tracks for 4 s
MOMENTS = random.Random(6)
SIGNAL_MOMENTS = {name: sorted(round(MOMENTS.uniform(0.0, 2.5), 2) for _ in range(3)) for name in ("SIGINT", "SIGTERM")}
KILL_MOMENTS = sorted(round(MOMENTS.uniform(0.8, 2.5), 2) for _ in range(2))


def signal_at(tmp_path, calibration, simulator, number: int, after_s: float) -> tuple[Outcome, Path]:
    child = start_cell_process(MAIN_JOB, tmp_path / "logs", calibration, simulator.address, duration_s=4)
    try:
        log = wait_for_log(tmp_path / "logs", child)
        time.sleep(after_s)
        child.send_signal(number)
        out, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
    return Outcome(child.returncode, out, err), log


@pytest.mark.parametrize("name, after_s", [(n, m) for n, ms in SIGNAL_MOMENTS.items() for m in ms])
def test_a_stop_signal_ends_interrupted_through_the_shutdown(name, after_s, tmp_path, calibration_file):
    with RobotSimulator(load_job(MAIN_JOB)) as simulator:
        outcome, log = signal_at(tmp_path, calibration_file, simulator, getattr(signal, name), after_s)
        assert outcome.code == 130, outcome
        assert "Traceback" not in outcome.err
        audited = audit(log)
        assert outcome.err_lines == [f"cell: interrupted: stopped by {name}",
                                     f"log sha256 chain: {audited.chain_sha256}"]
        assert outcome.out.splitlines()[-1] == f"log: {log}"
        commands = [r.command for r in simulator.replies]
        if simulator.clients_served:  # the link was up: SHUTDOWN, and the robot closed the client
            assert simulator.wait_shutdown(5.0)
            assert any("SHUTDOWN" in text for _, text in simulator.events)
        assert simulator.phase == (Phase.STOPPED if CMD_START in commands else Phase.WAITING)
        assert not simulator.arms_moving
    contents = read_log(log)
    assert (contents.seal.outcome, contents.seal.exit_code) == ("interrupted", 130)
    # every frame tracked has its reply: one GRIPPERS per frame after the one before START
    assert len(contents.frames) == max(0, commands.count(CMD_GRIPPERS) - 1)
    assert audited.ok


@pytest.mark.parametrize("after_s", KILL_MOMENTS)
def test_sigkill_leaves_a_readable_log_and_the_robot_stops_the_arms(after_s, tmp_path, calibration_file, capsys):
    with RobotSimulator(load_job(MAIN_JOB)) as simulator:
        outcome, log = signal_at(tmp_path, calibration_file, simulator, signal.SIGKILL, after_s)
        assert outcome.code == -signal.SIGKILL
        # the process is gone: the robot sees its connection drop (or its watchdog) and stops the arms
        deadline = time.monotonic() + 4.0
        while simulator.arms_moving and time.monotonic() < deadline:
            time.sleep(0.02)
        assert simulator.phase == Phase.STOPPED and not simulator.arms_moving
        assert not any("SHUTDOWN" in text for _, text in simulator.events)
        frames_answered = [r.command for r in simulator.replies].count(CMD_GRIPPERS) - 1

    contents = read_log(log)
    assert contents.seal is None
    indices = [frame.index for frame in contents.frames]
    assert indices == sorted(set(indices)) and len(indices) >= frames_answered - 2  # all but the last one or two
    audited = cli(["audit", log], capsys)
    assert audited.code == 1
    findings = [line.split()[0] for line in audited.out.splitlines()[1:] if not line.startswith("  chain")]
    assert set(findings) <= {"cut", "seal"}, audited.out  # exactly the cut and the missing seal, nothing altered
    replayed = cli(["replay", log, "--no-progress"], capsys)
    assert replayed.code == 0, replayed.out + replayed.err  # the recorded frames replay identically


#: the camera's native teardown taking the process down, as librealsense's playback once did in a
#: thread of its own: a segmentation fault while the camera stops
CRASH_IN_CAMERA_STOP = """
import os, signal
import cell.camera.synthetic
cell.camera.synthetic.SyntheticCamera.stop = lambda self: os.kill(os.getpid(), signal.SIGSEGV)
"""


def test_a_crash_as_the_camera_stops_keeps_every_frame_and_the_shutdown(tmp_path, calibration_file):
    """The camera stops after the robot's SHUTDOWN. What the log holds is on the operating system
    by then, so a crash there loses nothing recorded: every frame the robot answered for, and the
    SHUTDOWN sent, are in the log, which lacks only its seal (audit: the cut and the missing seal)."""
    with RobotSimulator(load_job(MAIN_JOB)) as simulator:
        child = start_cell_process(MAIN_JOB, tmp_path / "logs", calibration_file, simulator.address, duration_s=2,
                                   before=CRASH_IN_CAMERA_STOP)
        try:
            _, err = child.communicate(timeout=120)
        finally:
            if child.poll() is None:
                child.kill()
        assert child.returncode == -signal.SIGSEGV, (child.returncode, err)
        assert simulator.wait_shutdown(5.0)
        frames_answered = [r.command for r in simulator.replies].count(CMD_GRIPPERS) - 1
    contents = read_log(next((tmp_path / "logs").glob("*.mcap")))
    assert contents.seal is None
    assert frames_answered > 10 and len(contents.frames) == frames_answered
    assert any("SHUTDOWN sent" in event.text for event in contents.events), contents.events[-3:]


def test_a_signal_while_the_cell_is_assembled_is_kept(cell, monkeypatch):
    """SIGTERM before the supervisor exists: the job still ends interrupted, sealed, nothing connected."""
    real_assemble = run_module.assemble

    def assemble_under_a_signal(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)  # handled by cell run, not the default (which kills)
        return real_assemble(*args, **kwargs)

    monkeypatch.setattr(run_module, "assemble", assemble_under_a_signal)
    run = cell.run()
    assert run.code == 130 and run.message == "cell: interrupted: stopped by SIGTERM"
    assert run.simulator.clients_served == 0
    assert read_log(run.log).seal.outcome == "interrupted" and audit(run.log).ok
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # restored after the job
