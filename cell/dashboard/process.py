"""The dashboard drawn in a process of its own: rendering never holds the cell's interpreter lock.

Turning a snapshot into terminal text with rich costs about 17 ms of Python
per frame of the dashboard; in the cell's process that is 17 ms during which
the tracking loop cannot run. Here a child process (started with `spawn`, so
it shares no locks or threads with the cell) renders each snapshot into the
escape-coded text of one screen and sends it back; the caller only writes it.
"""

from __future__ import annotations

import io
import multiprocessing
import os
from multiprocessing.connection import Connection

from cell.dashboard.snapshot import Snapshot
from cell.signals import ignore_stop_signals

#: how much lower than the cell's the rendering process's scheduling priority is (nice increment)
DASHBOARD_NICENESS = 10


class RenderProcess:
    """`render(snapshot, width, height, color_system)` -> the screen's text, computed in the child."""

    def __init__(self):
        context = multiprocessing.get_context("spawn")
        self._conn, child = context.Pipe(duplex=True)
        self._process = context.Process(target=_serve, args=(child,), name="cell dashboard", daemon=True)
        self._process.start()
        child.close()

    def render(self, snapshot: Snapshot, width: int, height: int, color_system: str | None) -> str:
        self._conn.send((snapshot, width, height, color_system))
        ok, text = self._conn.recv()
        if not ok:
            raise RuntimeError(text)
        return text

    def close(self) -> None:
        try:
            self._conn.send(None)
        except OSError:
            pass  # the child is gone already
        self._process.join(timeout=5.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()
        self._conn.close()


def screen_text(snapshot: Snapshot, width: int, height: int, color_system: str | None) -> str:
    """The dashboard as the text a terminal of `width` x `height` shows, cut to its height."""
    from rich.console import Console

    from cell.dashboard.render import render

    out = io.StringIO()
    console = Console(file=out, width=width, height=height, force_terminal=True, color_system=color_system,
                      legacy_windows=False)
    console.print(render(snapshot))
    lines = out.getvalue().splitlines()
    return "\n".join(lines[: max(1, height - 1)]) + "\n"


def _serve(conn: Connection) -> None:
    # The operator's Ctrl-C and a SIGTERM are the cell's to handle: the child ends when the cell closes the pipe.
    ignore_stop_signals()
    # Where cores are short, the tracking loop and the log writer go first: a screen drawn a little late costs
    # nothing, a frame late costs the job
    os.nice(DASHBOARD_NICENESS)
    while True:
        try:
            request = conn.recv()
        except (EOFError, OSError):
            return
        if request is None:
            return
        try:
            conn.send((True, screen_text(*request)))
        except Exception as exc:  # noqa: BLE001 - the caller reports it
            conn.send((False, f"{type(exc).__name__}: {exc}"))
