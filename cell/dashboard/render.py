"""Snapshot -> rich renderable, and the one-line form for logs that are not a terminal.

`render` is a pure function of the snapshot; it composes small panels (header,
robot link, camera, tracker, two views of the shape, events). The views look at
the cell as an operator facing the robot does, like the camera image: base +y
to the right; the top view has base x growing down the screen (the robot at the
top), the side view has z up.
"""

from __future__ import annotations

import math

import numpy as np
from rich import box
from rich.console import Group, RenderableType
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from cell.dashboard.canvas import plot_polyline
from cell.dashboard.snapshot import Snapshot
from cell.text import printable

#: a view spans at least this much (mm) so that a straight DLO's noise is not blown up
MIN_VIEW_SPAN_MM = 60.0
VIEW_MARGIN = 0.08  # of the span, on each side
_LEVEL_STYLE = {"info": "cyan", "warning": "yellow", "error": "bold red"}
_STATUS_STYLE = {"tracked": "bold green", "degraded": "bold yellow", "lost": "bold red"}
_DASH = "—"


def render(snapshot: Snapshot, *, plot_width: int = 40, plot_height: int = 12, max_events: int = 6) -> RenderableType:
    """The dashboard for one snapshot."""
    status = Table.grid(expand=True, padding=(0, 1))
    for _ in range(3):
        status.add_column(ratio=1)
    status.add_row(_robot_panel(snapshot), _camera_panel(snapshot), _tracker_panel(snapshot))
    views = Table.grid(padding=(0, 1))
    views.add_column()
    views.add_column()
    top, side = shape_views(snapshot, plot_width, plot_height)
    views.add_row(Panel(Text("\n".join(top), no_wrap=True, overflow="crop"), title="top view (base x-y, from above)", box=box.ROUNDED),
                  Panel(Text("\n".join(side), no_wrap=True, overflow="crop"), title="side view (base y-z, from the front)", box=box.ROUNDED))
    return Group(_header(snapshot), status, views, _events_panel(snapshot, max_events))


def plain_line(snapshot: Snapshot) -> str:
    """One line of plain text for a log or a pipe (no colour, no cursor moves)."""
    r, c, t = snapshot.robot, snapshot.camera, snapshot.tracker
    return printable(f"[{snapshot.elapsed_s:8.1f} s] {snapshot.job_name} {snapshot.state}"
            f" | robot {r.phase or _DASH} rtt {_num(r.rtt_last_ms, '.1f')}/{_num(r.rtt_p50_ms, '.1f')} ms"
            f" req {r.requests}"
            f" | camera {_num(c.fps_measured, '.1f')} fps {c.frames} frames {c.dropped} dropped"
            f" | tracker {t.status or _DASH} pts {len(snapshot.shape_base_m)}"
            f" amse_xy {_num(t.amse_xy_cm2, '.3f')} amse_xz {_num(t.amse_xz_cm2, '.3f')} cm2"
            f" length {_num(t.length_mm, '.0f')}/{_num(t.held_length_mm, '.0f')} mm held"
            f" unseen {_num(t.unseen_mm, '.0f')} mm"
            f" latency p50 {_num(t.latency_p50_ms, '.0f')} p99 {_num(t.latency_p99_ms, '.0f')} ms"
            f" tracked/degraded/lost {t.frames_tracked}/{t.frames_degraded}/{t.frames_lost}")


def shape_views(snapshot: Snapshot, width: int, height: int) -> tuple[list[str], list[str]]:
    """The top and side views as text rows, with axes labelled in mm."""
    shape_mm = snapshot.shape_base_m * 1000.0
    grips = [(p, ch) for p, ch in ((snapshot.robot.right_base_mm, "R"), (snapshot.robot.left_base_mm, "L"))
             if p is not None]
    grips_mm = np.array([p for p, _ in grips], dtype=np.float64).reshape(-1, 3)
    everything = np.vstack([shape_mm, grips_mm])
    y_range = _range(everything[:, 1])
    x_lo, x_hi = _range(everything[:, 0])
    top = _framed(shape_mm[:, [1, 0]], [(p[1], p[0], ch) for p, ch in grips], width, height,
                  y_range, (x_hi, x_lo), "y mm", "x mm")
    side = _framed(shape_mm[:, [1, 2]], [(p[1], p[2], ch) for p, ch in grips], width, height,
                   y_range, _range(everything[:, 2]), "y mm", "z mm")
    return top, side


def _range(values_mm: np.ndarray) -> tuple[float, float]:
    finite = values_mm[np.isfinite(values_mm)]
    if finite.size == 0:
        return (-MIN_VIEW_SPAN_MM / 2, MIN_VIEW_SPAN_MM / 2)
    lo, hi = float(finite.min()), float(finite.max())
    span = max(hi - lo, MIN_VIEW_SPAN_MM)
    centre = (lo + hi) / 2
    half = span * (0.5 + VIEW_MARGIN)
    return (centre - half, centre + half)


def _framed(points_uv, marks, width, height, u_range, v_range, u_label, v_label) -> list[str]:
    """The canvas with a vertical axis (bottom and top values) and a horizontal one."""
    rows = plot_polyline(points_uv, width, height, x_range=u_range, y_range=v_range, marks=marks)
    v_bottom, v_top = f"{v_range[0]:.0f}", f"{v_range[1]:.0f}"
    pad = max(len(v_bottom), len(v_top), len(v_label))
    out = [f"{v_label:>{pad}}  "]
    for i, row in enumerate(rows):
        label = v_top if i == 0 else v_bottom if i == len(rows) - 1 else ""
        out.append(f"{label:>{pad}} {'┤' if label else '│'}{row}")
    out.append(" " * pad + " └" + "─" * width)
    u_left, u_right = f"{u_range[0]:.0f}", f"{u_range[1]:.0f}"
    gap = max(1, width - len(u_left) - len(u_right) - len(u_label))
    out.append(" " * (pad + 2) + u_left + " " * (gap // 2) + u_label + " " * (gap - gap // 2) + u_right)
    return out


def _header(snapshot: Snapshot) -> RenderableType:
    title = Text.assemble(("cell ", "bold"), (printable(snapshot.job_name), "bold cyan"),
                          f"  {printable(snapshot.dlo)}  ", ("state ", "dim"),
                          (printable(snapshot.state), "bold magenta"), ("  elapsed ", "dim"),
                          _clock(snapshot.elapsed_s))
    lines = [title]
    if snapshot.description:
        lines.append(Text(printable(snapshot.description), overflow="fold"))
    lines.append(Text(printable(" → ".join(snapshot.state_path) if snapshot.state_path else _DASH), style="dim"))
    if snapshot.log_path:
        lines.append(Text(printable(f"log {snapshot.log_path}"), style="dim"))
    return Panel(Group(*lines), box=box.HEAVY)


def _pairs(title: str, rows: list[tuple[str, str | Text]]) -> Panel:
    table = Table.grid(padding=(0, 1))
    table.add_column(style="dim", no_wrap=True)
    table.add_column(overflow="fold")
    for name, value in rows:
        # a plain str would be read as rich markup: "[" in an address or a camera's name is text here
        table.add_row(name, value if isinstance(value, Text) else Text(printable(value)))
    return Panel(table, title=title, box=box.ROUNDED)


def _robot_panel(snapshot: Snapshot) -> Panel:
    r = snapshot.robot
    return _pairs("robot link", [
        ("address", r.address or _DASH),
        ("phase", Text(printable(r.phase or _DASH), style="bold")),
        ("rtt", f"{_num(r.rtt_last_ms, '.1f')} ms (p50 {_num(r.rtt_p50_ms, '.1f')} ms)"),
        ("right", _point_mm(r.right_base_mm)),
        ("left", _point_mm(r.left_base_mm)),
        ("requests", str(r.requests)),
    ])


def _camera_panel(snapshot: Snapshot) -> Panel:
    c = snapshot.camera
    return _pairs("camera", [
        ("device", c.description or _DASH),
        ("rate", f"{_num(c.fps_measured, '.1f')} fps"),
        ("frames", str(c.frames)),
        ("dropped", Text(str(c.dropped), style="yellow" if c.dropped else "")),
    ])


def _tracker_panel(snapshot: Snapshot) -> Panel:
    t = snapshot.tracker
    counts = " ".join(f"{stage}={n}" for stage, n in t.counts.items()) or _DASH
    return _pairs("tracker", [
        ("status", Text(printable(t.status or _DASH), style=_STATUS_STYLE.get(t.status, "bold"))),
        ("counts", counts),
        ("AMSE", f"xy {_num(t.amse_xy_cm2, '.3f')} xz {_num(t.amse_xz_cm2, '.3f')} cm²"),
        ("length", f"{_num(t.length_mm, '.0f')} of {_num(t.held_length_mm, '.0f')} mm held"),
        ("unseen", f"{_num(t.unseen_mm, '.0f')} mm at most"),
        ("latency", f"p50 {_num(t.latency_p50_ms, '.0f')} p99 {_num(t.latency_p99_ms, '.0f')} ms"),
        ("frames", f"tracked={t.frames_tracked} degraded={t.frames_degraded} lost={t.frames_lost}"),
    ])


def _events_panel(snapshot: Snapshot, max_events: int) -> Panel:
    table = Table.grid(padding=(0, 1))
    table.add_column(justify="right", style="dim", no_wrap=True)
    table.add_column(no_wrap=True)
    table.add_column(overflow="fold")
    for time_s, level, text in snapshot.events[-max_events:] if max_events > 0 else ():
        table.add_row(f"{time_s:.1f} s", Text(printable(level), style=_LEVEL_STYLE.get(level, "")),
                      Text(printable(text)))
    if not snapshot.events:
        table.add_row("", "", Text("no events yet", style="dim"))
    return Panel(table, title="events", box=box.ROUNDED)


def _num(value: float | None, fmt: str) -> str:
    return _DASH if value is None or not math.isfinite(value) else format(value, fmt)


def _point_mm(point: tuple[float, float, float] | None) -> str:
    if point is None:
        return _DASH
    return "(" + ", ".join(_num(v, ".1f") for v in point) + ") mm"


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds):
        return _DASH
    minutes, secs = divmod(max(seconds, 0.0), 60.0)
    return f"{int(minutes):02d}:{secs:04.1f}"
