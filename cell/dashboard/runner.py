"""Keeps the dashboard on screen while the cell runs, without ever holding the cell up.

The tracking loop only publishes snapshots (the supervisor's `get_snapshot`
returns the latest one, never waits); a thread of the runner's own takes the
latest and redraws it: on a terminal at `refresh_hz`, rendered by a process of
its own (cell.dashboard.process: rendering would hold the cell's interpreter
lock for ~17 ms a frame), elsewhere (CI, a pipe, a file) as one `plain_line`
every `plain_interval_s`. `start()` returns once the first screen is shown.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from rich.console import Console

from cell.dashboard.process import RenderProcess
from cell.dashboard.render import plain_line
from cell.dashboard.snapshot import Snapshot


class DashboardRunner:
    """`start()` and `stop()` may be called any number of times; `stop()` shows the
    final snapshot once (the full dashboard on a terminal, a line elsewhere)."""

    def __init__(self, console: Console, get_snapshot: Callable[[], Snapshot], refresh_hz: float = 4.0,
                 plain_interval_s: float = 5.0):
        if refresh_hz <= 0 or plain_interval_s <= 0:
            raise ValueError(f"refresh_hz ({refresh_hz}) and plain_interval_s ({plain_interval_s}) must be > 0")
        self._console = console
        self._get_snapshot = get_snapshot
        self._period_s = 1.0 / refresh_hz if console.is_terminal else plain_interval_s
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._renderer: RenderProcess | None = None
        self._erase = ""  # moves the cursor back over the last screen drawn, and clears it
        self._last_problem = ""

    @property
    def running(self) -> bool:
        return self._thread is not None

    def start(self) -> None:
        with self._lock:
            if self._thread is not None:
                return
            self._stop.clear()
            if self._console.is_terminal:
                self._renderer = RenderProcess()
                self._erase = ""
            # the first screen before the job begins: the render process's start (importing rich,
            # about half a second of CPU) then never competes with the tracking loop
            self._show()
            self._thread = threading.Thread(target=self._loop, name="dashboard", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        with self._lock:
            if self._thread is None:
                return
            self._stop.set()
            self._thread.join()
            self._thread = None
            self._show()  # the final state stays on screen / in the log
            if self._renderer is not None:
                self._renderer.close()
                self._renderer = None

    def __enter__(self) -> "DashboardRunner":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _loop(self) -> None:
        while not self._stop.wait(self._period_s):
            self._show()

    def _show(self) -> None:
        # The dashboard must never take the run down: a snapshot that cannot be
        # shown is reported once and the next one is tried.
        try:
            snapshot = self._get_snapshot()
            if self._renderer is not None:
                console = self._console
                text = self._renderer.render(snapshot, console.width, console.height, console.color_system)
                console.file.write(self._erase + text)
                console.file.flush()
                self._erase = f"\x1b[{text.count(chr(10))}F\x1b[J"
            else:
                self._console.print(plain_line(snapshot), markup=False, highlight=False, soft_wrap=True)
        except Exception as exc:  # noqa: BLE001 - reported, not hidden
            problem = f"dashboard: cannot show the cell's state: {type(exc).__name__}: {exc}"
            if problem != self._last_problem:
                self._last_problem = problem
                self._console.print(problem, markup=False, highlight=False, soft_wrap=True)
