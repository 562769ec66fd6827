"""replay: run a tracker again on a log's frames and gripper replies; is every shape bit-identical?

The caller builds the tracker from what the log recorded (its job text and
calibration, in the LogContents given to `make_tracker`, which holds the
records before the first frame); replay streams the frames, so a long log
need not fit in memory. Every field of a Shape is compared except
`latency_ms`, which measures time, not results.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cell.joblog import channels as ch
from cell.joblog.reader import Cut, Entry, LogContents, LogReader
from cell.joblog.scan import Scan
from cell.joblog.versions import collect_versions, differing_versions
from cell.values import Frame, GripperReply, Shape

TrackFn = Callable[[Frame, GripperReply], Shape]
_ARRAYS = ("points_cam_m", "points_base_m", "pixels", "coeffs_y", "coeffs_z", "fit_to_cam")
_FLOATS = ("amse_xy_cm2", "amse_xz_cm2")
_EXACT = ("frame_index", "status", "counts", "message")


@dataclass(frozen=True)
class FrameReplay:
    frame_index: int
    outcome: str  # identical, different, error (the tracker raised), skipped (nothing recorded to compare)
    differences: tuple[str, ...] = ()
    max_abs_difference: float = 0.0  # largest |recorded - replayed| over the numeric fields that differ


@dataclass(frozen=True)
class ReplayReport:
    path: Path
    frames: tuple[FrameReplay, ...]
    cut: Cut | None
    versions_recorded: dict[str, str] = field(default_factory=dict)  # the log's /cell/versions
    versions_here: dict[str, str] = field(default_factory=dict)  # this process's (collect_versions)

    @property
    def compared(self) -> int:
        return sum(1 for f in self.frames if f.outcome != "skipped")

    @property
    def identical(self) -> int:
        return sum(1 for f in self.frames if f.outcome == "identical")

    @property
    def ok(self) -> bool:
        """Every frame that could be compared is identical, and there was at least one."""
        return self.compared > 0 and self.identical == self.compared

    def format_report(self) -> str:
        head = (f"{self.path}: {self.identical} of {self.compared} frames identical"
                f"{'' if self.ok else ': NOT reproduced'}")
        lines = [head]
        if self.cut is not None:
            lines.append(f"  log {self.cut.describe()}")
        if not self.ok and self.versions_here:
            # other code or libraries explain a difference; the same ones leave the data or the machine
            differing = differing_versions(self.versions_recorded, self.versions_here)
            if differing:
                lines.append("  the log was made with other versions than this replay's (a shape is reproduced "
                             "with the code and libraries that made it):")
                lines += [f"    {line}" for line in differing]
            else:
                lines.append("  the log was made with the versions of this replay (cell's sources, libraries, "
                             "platform)")
        for frame in self.frames:
            if frame.outcome != "identical":
                detail = "; ".join(frame.differences)
                lines.append(f"  frame {frame.frame_index}: {frame.outcome}{': ' + detail if detail else ''}")
        return "\n".join(lines)


def _bits(value: float) -> bytes:
    return struct.pack("<d", float(value))


def _array_difference(name: str, recorded: np.ndarray, replayed: np.ndarray) -> tuple[str, float] | None:
    recorded, replayed = np.asarray(recorded), np.asarray(replayed)
    if recorded.dtype == replayed.dtype and recorded.shape == replayed.shape and recorded.tobytes() == replayed.tobytes():
        return None
    if recorded.shape != replayed.shape:
        return f"{name}: shape {recorded.shape} recorded, {replayed.shape} replayed", float("nan")
    with np.errstate(invalid="ignore"):
        delta = np.abs(recorded.astype(np.float64) - replayed.astype(np.float64))
    finite = delta[np.isfinite(delta)]
    biggest = float(finite.max()) if finite.size else 0.0
    if finite.size < delta.size:
        biggest = float("inf")  # a NaN or infinity where the other has a different value
    if recorded.dtype != replayed.dtype and biggest == 0.0:
        return f"{name}: dtype {recorded.dtype} recorded, {replayed.dtype} replayed", 0.0
    return f"{name}: max |difference| {biggest:.3g}", biggest


def compare_shapes(recorded: Shape, replayed: Shape) -> tuple[tuple[str, ...], float]:
    """(what differs, the largest numeric difference) between two shapes of one frame."""
    differences: list[str] = []
    biggest = 0.0
    for name in _EXACT:
        a, b = getattr(recorded, name), getattr(replayed, name)
        if a != b:
            differences.append(f"{name}: {a!r:.60} recorded, {b!r:.60} replayed")
    for name in _ARRAYS:
        found = _array_difference(name, getattr(recorded, name), getattr(replayed, name))
        if found:
            differences.append(found[0])
            biggest = max(biggest, found[1]) if not np.isnan(found[1]) else float("nan")
    for name in _FLOATS:
        a, b = getattr(recorded, name), getattr(replayed, name)
        if _bits(a) != _bits(b):
            delta = abs(float(a) - float(b))
            differences.append(f"{name}: {a!r} recorded, {b!r} replayed")
            biggest = max(biggest, delta) if np.isfinite(delta) else float("inf")
    return tuple(differences), biggest


def count_frames(path: str | Path) -> int:
    """How many frames a log holds, without decoding them (for a progress bar's total)."""
    scan = Scan(Path(path))
    return sum(1 for raw in scan.messages() if raw.topic == ch.FRAME)


def replay(path: str | Path, make_tracker: Callable[[LogContents], TrackFn],
           progress: Callable[[int, int], None] | None = None,
           observe: Callable[[Entry], None] | None = None) -> ReplayReport:
    """Re-run the tracker `make_tracker(head)` on every recorded frame and compare with the recorded shape.

    `progress(frames_done, frames_total)` is called after each frame. Raises
    LogReadError (or LogTamperedError) when the log cannot be trusted: a replay of
    altered data proves nothing. `observe(entry)`, if given, sees every entry first (a live viewer).
    """
    path = Path(path)
    total = count_frames(path) if progress is not None else 0
    reader = LogReader(path)
    head = LogContents(path=path)
    track: TrackFn | None = None
    frames: dict[int, Frame] = {}
    grippers: dict[int, GripperReply] = {}
    results: list[FrameReplay] = []
    done = 0
    for entry in reader:
        if observe is not None:
            observe(entry)
        if entry.kind not in ("frame", "grippers", "shape"):
            head.add(entry)
            continue
        if track is None:
            track = make_tracker(head)
        if entry.kind == "frame":
            frames[entry.value.index] = entry.value
        elif entry.kind == "grippers":
            grippers[entry.value[0]] = entry.value[1]
        else:
            results.append(_replay_one(entry.value, frames.pop(entry.value.frame_index, None),
                                       grippers.pop(entry.value.frame_index, None), track))
            done += 1
            if progress is not None:
                progress(done, total)
    for index in sorted(frames):
        results.append(FrameReplay(index, "skipped", ("no recorded shape" + (" (lost in the cut)" if reader.cut else ""),)))
    return ReplayReport(path, tuple(sorted(results, key=lambda r: r.frame_index)), reader.cut, dict(head.versions),
                        collect_versions())


def _replay_one(recorded: Shape, frame: Frame | None, reply: GripperReply | None, track: TrackFn) -> FrameReplay:
    index = recorded.frame_index
    if frame is None or reply is None:
        missing = "frame" if frame is None else "gripper reply"
        return FrameReplay(index, "skipped", (f"no recorded {missing} before its shape",))
    try:
        replayed = track(frame, reply)
    except Exception as exc:  # the tracker is the caller's code: one failing frame is a result, not a crash
        return FrameReplay(index, "error", (f"the tracker raised {type(exc).__name__}: {exc}",), float("nan"))
    differences, biggest = compare_shapes(recorded, replayed)
    return FrameReplay(index, "different" if differences else "identical", differences, biggest)
