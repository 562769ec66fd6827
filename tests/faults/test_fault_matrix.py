"""The fault matrix on the simulated cell (docs/faults.md): one row per fault, each run through `cell run`
in-process on real TCP and the synthetic D435i, asserting what the operator reads, the final state and
exit code, whether SHUTDOWN reached the robot, that the arms end still, and what the log holds."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest

from cell.camera import Faults as CameraFaults
from cell.joblog import read_log
from cell.joblog.audit import audit
from cell.rapid.protocol import CMD_ORIENTATIONS, CMD_SHUTDOWN, Phase
from cell.rapid.simulator import Faults as RobotFaults


@dataclass(frozen=True)
class Row:
    """A fault and what the cell must do about it."""

    robot: RobotFaults = RobotFaults()
    camera: CameraFaults = CameraFaults()
    tracker_fails_at: int | None = None  # the tracker's n-th frame raises (the real tracker underneath)
    state: str = "faulted"
    exit_code: int = 3
    words: tuple[str, ...] = ()  # in the operator's line, in this order
    shutdown: bool = True  # SHUTDOWN reached the robot
    phase: Phase = Phase.STOPPED  # where the arms end (WAITING: they never moved)
    tracked: bool = True  # frames were tracked before the fault
    overrides: dict = field(default_factory=dict)


ROWS = {
    "healthy run (for comparison)": Row(state="done", exit_code=0, words=("stopped after --duration",)),
    "robot refuses the connection": Row(
        robot=RobotFaults(refuse_connections=True), shutdown=False, phase=Phase.WAITING, tracked=False,
        words=("robot link: robot 127.0.0.1:", "refused the connection", "is the socket task running",
               "(while connecting, after 0 tracked frames)")),
    "connection dropped at the start": Row(
        robot=RobotFaults(drop_connection_at_request=1), shutdown=False, phase=Phase.WAITING, tracked=False,
        words=("robot link:", "closed the connection", "while answering GRIPPERS (0)", "(while connecting")),
    "connection dropped mid-job": Row(
        robot=RobotFaults(drop_connection_at_request=22), shutdown=False,
        words=("robot link:", "closed the connection", "while answering GRIPPERS (0)",
               "(while tracking, after 9 tracked frames)")),
    "connection dropped at an ORIENTATIONS": Row(
        robot=RobotFaults(drop_connection_at_request=23), shutdown=False,
        words=("robot link:", "closed the connection", "while answering ORIENTATIONS (1)",
               "(while tracking, after 9 tracked frames)")),
    "a protocol version 1 controller (no ORIENTATIONS)": Row(
        robot=RobotFaults(version_1=True), state="done", exit_code=0, words=("stopped after --duration",)),
    "connection dropped during shutdown": Row(
        robot=RobotFaults(drop_connection_at_command=CMD_SHUTDOWN),
        words=("robot link:", "closed the connection", "while answering SHUTDOWN (9)", "(while shutting down")),
    "reply delayed past the timeout": Row(
        robot=RobotFaults(delay_reply_s=1.6, delay_from_request=22), shutdown=False,
        words=("robot link:", "did not answer GRIPPERS (0) within 1.0 s", "connection dropped",
               "(while tracking, after 9 tracked frames)")),
    "short reply": Row(
        robot=RobotFaults(short_reply_at_request=22), shutdown=False,
        words=("robot link:", "closed the connection", "(got 18 of at least 36 bytes)", "(while tracking")),
    "wrong echo": Row(
        robot=RobotFaults(wrong_echo_at_request=22), shutdown=False,
        words=("robot link:", "answered GRIPPERS (0) with a reply to START (3)", "connection dropped",
               "(while tracking")),
    "negative status": Row(
        robot=RobotFaults(negative_status_at_request=22),
        words=("robot link:", "refused GRIPPERS (0) with status -1 (arms not ready or stopped)", "(while tracking")),
    "arms not ready: START refused": Row(
        robot=RobotFaults(refuse_start=True), phase=Phase.WAITING, tracked=False,
        words=("robot link:", "refused START (3) with status -1", "(while starting, after 0 tracked frames)")),
    "emergency stop: both arm tasks stop": Row(
        robot=RobotFaults(stop_arms_at_s=0.4),
        words=("robot: the robot reported phase 3", "the right and left arm tasks faulted or stopped "
               "executing; both arms stopped (the controller's event log says why)", "(while tracking")),
    "arm fault: a motion error in the left arm": Row(
        robot=RobotFaults(arm_error_at_s=0.4, arm_error_arm="left"),
        words=("robot: the robot reported phase 3", "the left arm task faulted or stopped executing",
               "both arms stopped", "(while tracking")),
    "camera silent longer than the timeout": Row(
        camera=CameraFaults(stall_after_frames=12, stall_s=1.6),
        words=("camera: no frame from synthetic D435i", "for 1.0 s", "(while tracking, after 11 tracked frames)")),
    "camera silent shorter than the timeout (ridden out)": Row(
        camera=CameraFaults(stall_after_frames=12, stall_s=0.5), state="done", exit_code=0,
        words=("stopped after --duration",)),
    "camera frames stop mid-job": Row(
        camera=CameraFaults(stop_after_frames=12),
        words=("camera: no frame from synthetic D435i", "(while tracking, after 11 tracked frames)")),
    "camera lost while calibrating": Row(
        camera=CameraFaults(stop_after_frames=0), shutdown=False, phase=Phase.WAITING, tracked=False,
        words=("camera: no frame from synthetic D435i", "(while calibrating, after 0 tracked frames)")),
    "tracker raises on a frame": Row(
        tracker_fails_at=6,
        words=("tracker: LinAlgError: SVD did not converge", "(while tracking, after 5 tracked frames)")),
}


def duration_s(row: Row) -> float:
    """`--duration` for a row: 1.2 s where the run ends at it (done) or after it (a fault while shutting
    down); 8 s where a fault must come first while tracking. Those faults come at a request, a frame or a
    path time, within a second or two, and a loaded machine must not reach the duration before them: a
    fresh-clone CI run (2 cores, beside the floors' test run) took over 1.2 s for the 12 frames before a
    camera stall and ended done."""
    return 8.0 if any("(while tracking" in words for words in row.words) else 1.2


@pytest.mark.parametrize("name", list(ROWS))
def test_fault(name, cell):
    row = ROWS[name]
    if row.tracker_fails_at is not None:
        cell.fail_tracker_at_call(row.tracker_fails_at, np.linalg.LinAlgError("SVD did not converge"))
    run = cell.run(robot_faults=row.robot, camera_faults=row.camera, duration_s=duration_s(row), **row.overrides)

    # what the operator reads: one line naming what failed, where, and how far the job got
    assert run.code == row.exit_code, run.outcome
    assert "Traceback" not in run.outcome.err
    line = run.message
    assert line.startswith(f"cell: {row.state}: "), line
    positions = [line.find(words) for words in row.words]
    assert -1 not in positions and positions == sorted(positions), (line, row.words)
    report = audit(run.log)
    # then the sealed log's chain digest, to compare with a later audit, then where the log is
    said = run.outcome.err if row.exit_code else run.outcome.out
    assert [l for l in said.splitlines() if l.startswith(("cell: ", "log sha256"))] == [
        line, f"log sha256 chain: {report.chain_sha256}"]
    if row.exit_code:
        assert len(run.outcome.err_lines) == 2
    assert run.outcome.out.splitlines()[-1] == f"log: {run.log}"

    # the robot: SHUTDOWN when the link was usable, and the arms end still either way
    simulator = run.simulator
    assert simulator.released_by_cell
    events = " | ".join(text for _, text in simulator.events)
    assert ("SHUTDOWN (9)" in events or "SHUTDOWN:" in events) == row.shutdown, events
    # after a lost link the robot notices at once, or at its watchdog (2 s) at the latest
    assert simulator.settled(timeout_s=4.0) == row.phase, events
    assert not simulator.arms_moving

    # the log: sealed with the outcome, every frame the camera delivered after calibration, intact
    contents = read_log(run.log)
    assert (contents.seal.outcome, contents.seal.exit_code) == (row.state, row.exit_code)
    logged = [frame.index for frame in contents.frames]
    assert bool(logged) == row.tracked
    if logged:
        first = run.delivered.index(logged[0])
        assert run.delivered[first:] == logged  # no frame lost between the camera and the log
    assert report.ok, report.format_report()
    if row.exit_code:  # the log tells what failed too
        assert any(row.words[1] in entry.text for entry in contents.events if entry.level == "error")


@pytest.mark.parametrize("version_1", [False, True])
def test_the_dlo_directions_reach_the_log_where_the_controller_reports_them(cell, version_1):
    """Request numbering above: GRIPPERS 1, ORIENTATIONS 2, START 3, then frame k's GRIPPERS 2k + 2 and
    ORIENTATIONS 2k + 3. A version 1 controller is asked ORIENTATIONS once, and the job runs on grip points."""
    run = cell.run(robot_faults=RobotFaults(version_1=version_1))
    assert run.code == 0, run.outcome
    commands = run.simulator.commands
    contents = read_log(run.log)
    replies = list(contents.grippers.values())
    assert len(replies) >= 10
    if version_1:
        assert commands.count(CMD_ORIENTATIONS) == 1 and commands[:3] == [0, CMD_ORIENTATIONS, 3]
        assert all(r.right_tangent_base is None and r.left_tangent_base is None for r in replies)
        assert any("answers no ORIENTATIONS (RAPID link protocol version 1)" in e.text for e in contents.events)
    else:
        assert commands[:5] == [0, CMD_ORIENTATIONS, 3, 0, CMD_ORIENTATIONS]
        assert commands.count(CMD_ORIENTATIONS) == commands.count(0)
        for reply in replies:
            for tangent in (reply.right_tangent_base, reply.left_tangent_base):
                assert abs(np.linalg.norm(tangent) - 1.0) < 1e-9
            # both point from the right gripper towards the left one
            chord = reply.left_base_m - reply.right_base_m
            assert reply.right_tangent_base @ chord > 0 and reply.left_tangent_base @ chord > 0
        assert any("the tracker gets the DLO's direction at both grips" in e.text for e in contents.events)


def test_a_slow_tracker_start_is_said_before_the_camera_starts(cell, monkeypatch):
    """A first run on a machine compiles the tracker's kernels (seconds) before the camera starts: the
    operator reads why the cell waits there (here the threshold is 0 s, so any start is slow)."""
    from cell import supervisor

    monkeypatch.setattr(supervisor, "SLOW_TRACKER_START_S", 0.0)
    run = cell.run()
    assert run.code == 0, run.outcome
    contents = read_log(run.log)
    texts = [e.text for e in contents.events]
    ready = [e for e in contents.events if e.text.startswith("tracker ready in ")]
    assert len(ready) == 1 and "compiled on a first run" in ready[0].text, texts
    # before the camera streams (its frames would count as dropped), so before the robot link too
    camera_ready = [t for t in contents.transitions if t.trigger == "camera_ready"]
    link = [e for e in contents.events if e.text.startswith("robot link up")]
    assert camera_ready and link, (texts, contents.transitions)
    assert ready[0].log_time_ns < camera_ready[0].log_time_ns < link[0].log_time_ns
