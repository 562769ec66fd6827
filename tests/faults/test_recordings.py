"""`cell run --camera REC.db3`: the end of a recording ends the job; a file that is no recording is bad input."""

from __future__ import annotations

import pytest

from cell.job import load_job
from cell.joblog import read_log
from cell.rapid.simulator import Faults
from cell_harness import WatchedProcess
from faults_helpers import MAIN_JOB, record_simulated_cell


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    return record_simulated_cell(MAIN_JOB, tmp_path_factory.mktemp("recording") / "cell.db3", frames=12)


def test_the_end_of_a_recording_ends_the_job_done(cell, recording):
    run = cell.run("--camera", recording, duration_s=None)
    assert run.code == 0, (run.outcome.out, run.outcome.err)
    log = read_log(run.log)
    # every recorded frame was read; the ones before tracking went to checking the stored calibration
    assert run.delivered == list(range(12))
    assert run.message == f"cell: done: recording ended after {len(log.frames)} frames" and len(log.frames) >= 10
    assert [f.index for f in log.frames] == run.delivered[-len(log.frames):]
    # the robot simulator ran in a process of its own, answered SHUTDOWN and ended with the job
    assert isinstance(run.simulator, WatchedProcess) and not run.simulator.alive
    assert run.simulator.shutdown_received
    assert log.seal.outcome == "done" and log.seal.exit_code == 0
    assert [t.dest for t in log.transitions][-2:] == ["shutting_down", "done"]
    assert any(t.trigger == "recording_ended" for t in log.transitions)


@pytest.mark.parametrize("name, content", [("notes.db3", b"this is not a database\n"), ("empty.bag", b"")])
def test_a_file_that_is_no_recording_exits_2_before_anything_connects(cell, tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    run = cell.run("--camera", path, duration_s=None)
    assert run.code == 2
    lines = run.outcome.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"cell: {path}: not a playable RealSense recording")
    assert "Traceback" not in run.outcome.err and run.log is None
    assert not (tmp_path / "logs").exists() or not any((tmp_path / "logs").iterdir())
    assert run.simulator is None  # checked before a robot simulator was started: nothing connected


def test_a_robot_fault_ends_the_job_and_its_simulator_process(cell, recording):
    """The robot simulator's process drops the link (a fault injected in the child): exit 3, the process gone."""
    run = cell.run("--camera", recording, duration_s=None, robot_faults=Faults(drop_connection_at_request=5))
    assert run.code == 3, (run.outcome.out, run.outcome.err)
    assert run.message.startswith("cell: faulted: robot link: ") and "closed the connection" in run.message
    assert isinstance(run.simulator, WatchedProcess) and not run.simulator.alive
    assert run.simulator.commands and len(run.simulator.commands) == 4  # the fifth request was dropped unanswered
    assert read_log(run.log).seal.outcome == "faulted"


def test_frames_of_a_recording_without_their_colour_are_named_in_the_jobs_end(cell, recording, tmp_path):
    """Two frames' colour images lost from the recording: the job still ends done, with the others tracked,
    and its last line says what was not played and why."""
    import shutil
    import sqlite3

    cut = tmp_path / "two_colours_lost.db3"
    shutil.copy(recording, cut)
    with sqlite3.connect(cut) as db:
        color = "SELECT id FROM topics WHERE name LIKE '%/Color_0/image/%'"
        stamps = [t for (t,) in db.execute(f"SELECT DISTINCT timestamp FROM messages WHERE topic_id IN ({color}) "
                                           "ORDER BY timestamp")]
        assert len(stamps) == 12
        for stamp in stamps[5:7]:
            db.execute(f"DELETE FROM messages WHERE timestamp = ? AND topic_id IN ({color})", (stamp,))
    run = cell.run("--camera", cut, duration_s=None)
    assert run.code == 0, (run.outcome.out, run.outcome.err)
    log = read_log(run.log)
    tolerance_ms = 500.0 / load_job(MAIN_JOB).camera.fps
    assert run.message == (f"cell: done: recording ended after {len(log.frames)} frames; 2 depth frames found no "
                           f"colour frame within {tolerance_ms:.1f} ms of its timestamp")
    assert run.delivered == list(range(10))
    period_ms = 1000.0 / load_job(MAIN_JOB).camera.fps  # the recording's rate
    played = [round(f.timestamp_ms / period_ms) for f in log.frames]  # the recorded frame numbers
    assert played == [n for n in range(12) if n not in (5, 6)][-len(log.frames):]
    assert log.seal.outcome == "done"
