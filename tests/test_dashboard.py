"""The dashboard as an operator reads it: rendered to a recording console, as text."""

from __future__ import annotations

import io
import re
import threading
import time

import numpy as np
import pytest
from rich.console import Console

from cell.dashboard import (CameraSummary, DashboardRunner, RobotSummary, Snapshot, TrackerSummary, plain_line,
                            render)

Y_M = np.linspace(-0.25, 0.25, 100)
#: a DLO bowed away from the robot in the table plane (x grows with y^2) and sagging a little
PARABOLA_BASE_M = np.column_stack([0.40 + 2.0 * Y_M ** 2, Y_M, 0.12 + 0.3 * Y_M ** 2])


def a_snapshot(**overrides) -> Snapshot:
    values = dict(
        job_name="quadratic_dlo8", dlo="DLO8", state="tracking",
        state_path=("idle", "calibrating", "connecting", "tracking"),
        robot=RobotSummary(address="127.0.0.1:40123", phase="MOVING", rtt_last_ms=1.23, rtt_p50_ms=0.98,
                           right_base_mm=(380.0, -258.2, 130.0), left_base_mm=(390.0, 303.2, 120.0), requests=512),
        camera=CameraSummary(description="synthetic D435i 848x480", fps_measured=29.7, frames=514, dropped=3),
        tracker=TrackerSummary(status="degraded", counts={"depth": 120433, "mask": 5401, "contour": 3100,
                                                           "cloud": 140, "fit": 100},
                               amse_xy_cm2=0.045, amse_xz_cm2=1.512, latency_p50_ms=52.0, latency_p99_ms=88.4,
                               frames_tracked=500, frames_degraded=11, frames_lost=2),
        shape_base_m=PARABOLA_BASE_M,
        events=((0.0, "info", "job quadratic_dlo8 loaded"), (1.5, "warning", "calibration file reused"),
                (42.25, "error", "robot reply late by 310 ms")),
        elapsed_s=65.3, log_path="logs/quadratic_dlo8.mcap")
    values.update(overrides)
    return Snapshot(**values)


def shown(snapshot: Snapshot, width: int = 120) -> str:
    console = Console(record=True, width=width, file=io.StringIO())
    console.print(render(snapshot))
    return console.export_text()


def test_the_dashboard_shows_the_state_the_link_the_camera_and_the_tracker():
    text = shown(a_snapshot())
    for expected in ("quadratic_dlo8", "DLO8", "state tracking", "elapsed 01:05.3",
                     "idle → calibrating → connecting → tracking", "logs/quadratic_dlo8.mcap",
                     "127.0.0.1:40123", "MOVING", "1.2 ms (p50 1.0 ms)", "(380.0, -258.2, 130.0) mm",
                     "(390.0, 303.2, 120.0) mm", "requests 512",
                     "synthetic D435i 848x480", "29.7 fps", "frames  514", "dropped 3",
                     "degraded", "depth=120433", "mask=5401", "contour=3100", "cloud=140", "fit=100",
                     "xy 0.045 xz 1.512 cm²", "p50 52 p99 88 ms", "tracked=500", "degraded=11", "lost=2"):
        assert expected in text, expected


def test_the_last_events_are_listed_with_time_and_level():
    events = tuple((float(i), "info", f"event number {i}") for i in range(10))
    text = shown(a_snapshot(events=events))
    assert re.search(r"9\.0 s info\s+event number 9", text)
    assert "event number 4" in text and "event number 3" not in text  # the last six


def _view(text: str, title: str) -> tuple[list[str], tuple[float, float], tuple[float, float]]:
    """One view cut out of the rendered dashboard: its canvas rows, and the axis
    values printed at its (left, right) and (top, bottom) edges."""
    lines = text.splitlines()
    top = next(i for i, line in enumerate(lines) if title in line)
    start = lines[top].index(title)
    left = lines[top].rfind("╭", 0, start)
    right = lines[top].index("╮", start)
    rows, v_labels = [], []
    for j, line in enumerate(lines[top + 2:]):
        inner = line[left + 1:right]
        if "└" in inner:
            u_labels = [float(v) for v in re.findall(r"-?\d+", lines[top + 3 + j][left + 1:right])]
            break
        axis = inner.index("┤") if "┤" in inner else inner.index("│")
        if "┤" in inner:
            v_labels.append(float(inner[:axis]))
        rows.append(inner[axis + 1:axis + 41])
    return rows, (u_labels[0], u_labels[-1]), (v_labels[0], v_labels[-1])


def _lit(rows: list[str], row: int, col: int) -> bool:
    """Whether a braille dot is raised in the cell at (row, col) or next to it."""
    return any(0x2801 <= ord(rows[r][c]) <= 0x28FF
               for r in range(max(row - 1, 0), min(row + 2, len(rows)))
               for c in range(max(col - 1, 0), min(col + 2, len(rows[0]))))


def _cell(value: float, edges: tuple[float, float], cells: int) -> int:
    return int((value - edges[0]) / (edges[1] - edges[0]) * (cells - 1e-9))


def test_the_top_view_draws_the_tracked_parabola_where_its_axes_say():
    text = shown(a_snapshot())
    rows, (y_left, y_right), (x_top, x_bottom) = _view(text, "top view")
    assert len(rows) == 12 and all(len(r) == 40 for r in rows)
    # as the camera sees it: base y grows to the right, x grows down the screen
    assert y_left < -250 and y_right > 303 and x_top < 380 < 525 < x_bottom
    for point_m in PARABOLA_BASE_M[::9]:
        x_mm, y_mm = point_m[0] * 1000, point_m[1] * 1000
        assert _lit(rows, _cell(x_mm, (x_top, x_bottom), 12), _cell(y_mm, (y_left, y_right), 40)), point_m
    # nothing is drawn far from the curve: the vertex's column is empty below it
    vertex_col = _cell(0.0, (y_left, y_right), 40)
    assert all(row[vertex_col] == " " for row in rows[4:])
    # the grippers are marked where the robot says they are
    assert rows[_cell(380.0, (x_top, x_bottom), 12)][_cell(-258.2, (y_left, y_right), 40)] == "R"
    assert rows[_cell(390.0, (x_top, x_bottom), 12)][_cell(303.2, (y_left, y_right), 40)] == "L"
    assert "x mm" in text and "y mm" in text


def test_the_side_view_shows_the_sag_with_z_up():
    rows, (y_left, y_right), (z_top, z_bottom) = _view(shown(a_snapshot()), "side view")
    assert z_top > 139 and z_bottom < 120
    for point_m in PARABOLA_BASE_M[::9]:
        y_mm, z_mm = point_m[1] * 1000, point_m[2] * 1000
        assert _lit(rows, _cell(z_mm, (z_top, z_bottom), 12), _cell(y_mm, (y_left, y_right), 40)), point_m


def test_no_shape_and_unknown_values_render_without_failing():
    empty = Snapshot(job_name="linear_dlo1", dlo="DLO1", state="idle")
    text = shown(empty)
    assert "state idle" in text and "no events yet" in text and "—" in text
    nans = a_snapshot(shape_base_m=np.full((5, 3), np.nan), tracker=TrackerSummary(status="lost"),
                      robot=RobotSummary(right_base_mm=(np.nan, 0.0, 1.0)), elapsed_s=float("nan"))
    text = shown(nans)
    assert "lost" in text and "nan" not in text.lower()
    partly = PARABOLA_BASE_M.copy()
    partly[40:60] = np.nan
    assert "top view" in shown(a_snapshot(shape_base_m=partly))


def test_a_narrow_terminal_still_gets_every_panel():
    text = shown(a_snapshot(), width=80)
    for title in ("robot link", "camera", "tracker", "top view", "side view", "events"):
        assert title in text


def test_the_snapshot_is_a_copy_of_what_was_published():
    buffer = PARABOLA_BASE_M.copy()
    counts = {"fit": 100}
    snapshot = a_snapshot(shape_base_m=buffer, tracker=TrackerSummary(counts=counts))
    buffer[:] = 0.0
    counts["fit"] = 0
    assert snapshot.shape_base_m[0, 0] == pytest.approx(0.525)
    assert snapshot.tracker.counts == {"fit": 100}
    with pytest.raises(ValueError):
        snapshot.shape_base_m[0, 0] = 1.0


def test_the_plain_line_carries_the_numbers_on_one_line():
    line = plain_line(a_snapshot())
    assert "\n" not in line and "\x1b" not in line
    for expected in ("65.3 s", "quadratic_dlo8 tracking", "robot MOVING rtt 1.2/1.0 ms req 512",
                     "camera 29.7 fps 514 frames 3 dropped", "tracker degraded pts 100",
                     "amse_xy 0.045 amse_xz 1.512 cm2", "latency p50 52 p99 88 ms",
                     "tracked/degraded/lost 500/11/2"):
        assert expected in line, expected
    assert "rtt —/— ms" in plain_line(Snapshot(job_name="j", dlo="DLO1", state="idle"))


class Publisher:
    """What the supervisor does: keep the latest snapshot; hand it out without waiting."""

    def __init__(self):
        self.calls = 0
        self.fail_next = 0
        self._lock = threading.Lock()

    def __call__(self) -> Snapshot:
        with self._lock:
            self.calls += 1
            if self.fail_next:
                self.fail_next -= 1
                raise RuntimeError("half-built snapshot")
            return a_snapshot(elapsed_s=float(self.calls))


def wait_for(condition, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, "the dashboard thread did not get there"
        time.sleep(0.005)


def test_off_a_terminal_the_runner_prints_plain_lines_and_stops_cleanly():
    out = io.StringIO()
    console = Console(file=out, width=300)
    assert not console.is_terminal
    publisher = Publisher()
    runner = DashboardRunner(console, publisher, plain_interval_s=0.01)
    runner.start()
    runner.start()  # idempotent: still one thread
    assert sum(t.name == "dashboard" for t in threading.enumerate()) == 1
    wait_for(lambda: publisher.calls >= 3)
    runner.stop()
    lines = out.getvalue().splitlines()
    calls = publisher.calls
    runner.stop()  # idempotent: no second final line
    assert len(out.getvalue().splitlines()) == len(lines) and publisher.calls == calls
    assert not runner.running and not any(t.name == "dashboard" for t in threading.enumerate())
    assert len(lines) == calls >= 4
    assert all("quadratic_dlo8 tracking | robot MOVING" in line for line in lines)
    assert lines[-1].startswith(f"[{calls:8.1f} s]")  # the final line is the latest snapshot


def test_a_snapshot_that_cannot_be_shown_is_reported_once_and_the_dashboard_goes_on():
    out = io.StringIO()
    publisher = Publisher()
    publisher.fail_next = 2
    with DashboardRunner(Console(file=out, width=300), publisher, plain_interval_s=0.01):
        wait_for(lambda: publisher.calls >= 4)
    text = out.getvalue()
    assert text.count("dashboard: cannot show the cell's state: RuntimeError: half-built snapshot") == 1
    assert "quadratic_dlo8 tracking" in text


def test_on_a_terminal_the_runner_redraws_live_and_leaves_the_final_dashboard():
    out = io.StringIO()
    console = Console(file=out, width=120, height=60, force_terminal=True, color_system="standard")
    publisher = Publisher()
    runner = DashboardRunner(console, publisher, refresh_hz=200)
    runner.start()
    wait_for(lambda: publisher.calls >= 3)
    runner.stop()
    runner.stop()
    text = out.getvalue()
    assert "\x1b[" in text  # cursor movement and colour: a live display
    assert "top view" in text and "MOVING" in text and "tracker" in text
    assert f"elapsed 00:{publisher.calls:04.1f}" in re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text)


def test_the_runner_refuses_a_rate_of_zero():
    with pytest.raises(ValueError, match="must be > 0"):
        DashboardRunner(Console(file=io.StringIO()), Publisher(), refresh_hz=0)


def test_the_tracker_panel_shows_the_length_against_the_held_length_and_the_unseen_stretch():
    curve = TrackerSummary(status="tracked", amse_xy_cm2=float("nan"), amse_xz_cm2=float("nan"), length_mm=512.4,
                           held_length_mm=520.0, unseen_mm=43.6)
    text = shown(a_snapshot(tracker=curve))
    assert "512 of 520 mm held" in text and "unseen  44 mm at most" in text and "xy — xz — cm²" in text
    # a log or a pipe gets them on its one line too
    assert "amse_xy — amse_xz — cm2 length 512/520 mm held unseen 44 mm" in plain_line(a_snapshot(tracker=curve))


def test_the_published_snapshot_follows_frames_at_its_rate_and_states_and_events_at_once():
    """The supervisor reports every frame; a snapshot is built at most every min_interval_s for frames,
    at once for a new state or event, and on demand at the end."""
    from types import SimpleNamespace

    from cell.job import load_job
    from cell.snapshots import LatestSnapshot
    from cell.supervisor import CellParts, Supervisor

    now = [100.0]
    clock = lambda: now[0]  # noqa: E731
    parts = CellParts(camera=None, robot=None, robot_address="127.0.0.1:1025", log=SimpleNamespace(path="job.mcap"),
                      calibrate=None, make_tracker=None)
    publish = LatestSnapshot(min_interval_s=0.1, clock=clock)
    supervisor = Supervisor(load_job("jobs/quadratic_dlo8.yaml"), parts, on_change=publish, clock=clock)
    with pytest.raises(LookupError):
        publish.get()
    publish(supervisor)
    assert publish.get().camera.frames == 0
    for _ in range(5):  # five frames within the interval: the screen may lag them
        supervisor.telemetry.frames += 1
        now[0] += 0.01
        publish(supervisor)
    assert publish.get().camera.frames == 0
    now[0] += 0.05
    publish(supervisor)
    assert publish.get().camera.frames == 5
    supervisor.telemetry.frames += 1
    supervisor._note("info", "robot link up")  # an event: shown at once (its own publish)
    assert publish.get().camera.frames == 6 and publish.get().events[-1][2] == "robot link up"
    supervisor.telemetry.frames += 1
    supervisor.begin()  # a state change: shown at once (the log here cannot take it; noted, not raised)
    assert publish.get().state == "configuring_camera" and publish.get().camera.frames == 7
    supervisor.telemetry.frames += 1
    publish(supervisor)
    assert publish.get().camera.frames == 7
    publish(supervisor, force=True)
    assert publish.get().camera.frames == 8


def test_the_first_screen_is_shown_before_start_returns():
    """On a terminal the render process is up and has drawn once before the job begins; off one, the first line."""
    for console in (Console(file=io.StringIO(), width=120, height=60, force_terminal=True, color_system="standard"),
                    Console(file=io.StringIO(), width=300)):
        publisher = Publisher()
        runner = DashboardRunner(console, publisher, refresh_hz=0.01, plain_interval_s=100.0)
        runner.start()
        try:
            assert publisher.calls == 1
            assert "quadratic_dlo8" in console.file.getvalue()
        finally:
            runner.stop()


def test_the_rendering_process_yields_the_cores_to_the_cell():
    import os

    from cell.dashboard.process import DASHBOARD_NICENESS, RenderProcess

    renderer = RenderProcess()
    try:
        text = renderer.render(a_snapshot(), 100, 30, None)  # answered: the child has set its priority
        assert text.strip()
        child = os.getpriority(os.PRIO_PROCESS, renderer._process.pid)
        assert child == min(19, os.getpriority(os.PRIO_PROCESS, 0) + DASHBOARD_NICENESS)
    finally:
        renderer.close()
