"""Playback of a RealSense recording (.bag, ROS 1; .db3, ROS 2), every frame once.

The recording is opened as a librealsense playback device and its depth and
colour sensors are started with a callback of the camera's own, not through
`rs.pipeline`: the pipeline's syncer can drop the first frames of a recording
(`cell.camera.pairing` says why), and the camera knows from the stream profiles
that both streams will come, so it pairs them itself, by timestamp.

Playback is not real time: librealsense reads the next frame only when the
callback has returned, so a slow tracker sees every recorded frame, and a replay
runs as fast as the tracker does. The callback runs on librealsense's playback
thread and assembles each pair there (processing, copying the pixels out), a few
frames ahead of the caller at most: the caller's `next_frame` only takes the next
one, and waits for it as long as a recording may take (a busy machine delays a
frame, it does not lose it). Playback reports "stopped" only after the callback
of the last frame has returned (librealsense 2.59, measured with a callback that
sleeps: each frame's callback returns before the next frame is read); a frame
handed over just before is still taken (`_after_empty_wait`).
"""

from __future__ import annotations

import queue
import threading
import time
from pathlib import Path

import pyrealsense2 as rs

from cell.camera.assembled import AssembledCamera, device_info
from cell.camera.frames import FrameAssembler
from cell.camera.geometry import geometry_from_profiles
from cell.camera.pairing import FramesetJoiner, StreamPairer, pair_tolerance_ms
from cell.camera.source import CameraError, CameraLost, RecordingEnded, RecordingError
from cell.values import Frame

RECORDING_SUFFIXES = (".bag", ".db3")
#: How often the caller looks whether playback has stopped while it waits for a frame.
_END_POLL_S = 0.02
#: Frames assembled ahead of the caller, at most (an 848x480 frame is 2 MB).
_READ_AHEAD = 3
#: The caller's longest wait for the next frame: a recording that delivers nothing for this long is lost.
_FRAME_TIMEOUT_S = 10.0
#: How long a playback that has not begun playing yet may report "stopped" before that means an empty recording.
_START_S = 2.0
#: The streams a recording must hold, as an operator's message names them.
_STREAMS = {rs.stream.depth: "depth", rs.stream.color: "colour"}


class RecordingCamera(AssembledCamera):
    """Frames of a recorded depth + colour session, in order, each exactly once."""

    def __init__(self, path: str | Path, processing: str = "raw"):
        super().__init__(processing)
        self.path = Path(path)
        if self.path.suffix.lower() not in RECORDING_SUFFIXES:
            raise RecordingError(str(self.path), f"a recording ends in {' or '.join(RECORDING_SUFFIXES)}")
        self._device_name = ""
        self._device: rs.device | None = None  # the playback's own; its sensors need it alive
        self._playback: rs.playback | None = None
        self._sensors: list[rs.sensor] = []
        self._pairer: StreamPairer | None = None
        self._joiner: FramesetJoiner | None = None
        self._ahead: queue.Queue | None = None
        self._stopping = threading.Event()
        self._pairing = threading.Lock()
        self._end: Exception | None = None
        self._started = 0.0
        self._played = False

    @property
    def description(self) -> str:
        device = f" of {self._device_name}" if self._device_name else ""
        return f"recording {self.path.name}{device}, {self.processing} depth"

    @property
    def frames_dropped(self) -> int:
        """Gaps in the delivered frames' depth numbers (a recorded camera's own drops, and frames that
        found no partner), and depth frames without a partner before the first pair and after the last."""
        edges = self._pairer.edge_drops if self._pairer is not None else 0
        return super().frames_dropped + edges

    def start(self) -> None:
        if self._playback is not None:
            raise CameraError(f"{self.description} is already started")
        if not self.path.is_file():
            raise RecordingError(str(self.path), "no such recording")
        try:
            device = rs.context().load_device(str(self.path))
            playback = device.as_playback()
            # before any sensor starts: in real time, frames the caller is late for would be skipped
            playback.set_real_time(False)
            profiles = _stream_profiles(device)
            depth, color = profiles[rs.stream.depth][1], profiles[rs.stream.color][1]
            geometry = geometry_from_profiles(depth, color, device.first_depth_sensor().get_depth_scale())
            self._assembler = FrameAssembler(geometry, self.processing, color.format())
        except (RuntimeError, CameraError) as exc:
            raise self._unplayable(str(exc)) from None
        self._device_name = device_info(device, rs.camera_info.name)
        self._device, self._playback, self._end, self._played = device, playback, None, False
        self._pairer = StreamPairer(pair_tolerance_ms(depth.fps(), color.fps()))
        self._joiner = FramesetJoiner()
        self._ahead = queue.Queue(maxsize=_READ_AHEAD)
        self._stopping.clear()
        self._started = time.monotonic()
        by_sensor: dict[int, tuple[rs.sensor, list]] = {}
        for sensor, profile in profiles.values():  # one sensor may stream both (a software device's)
            by_sensor.setdefault(id(sensor), (sensor, []))[1].append(profile)
        try:
            for sensor, opened in by_sensor.values():
                sensor.open(opened)
                self._sensors.append(sensor)
            # paused until every stream has started: a frame read before its sensor started would be skipped
            playback.pause()
            for sensor in self._sensors:
                sensor.start(self._on_frame)
            playback.resume()
        except RuntimeError as exc:
            self.stop()
            raise self._unplayable(str(exc)) from None

    def _unplayable(self, reason: str) -> RecordingError:
        return RecordingError(str(self.path), f"not a playable RealSense recording with depth and colour ({reason})")

    def _on_frame(self, frame: rs.frame) -> None:
        """librealsense's playback thread: pair, assemble and hand over (blocking while the caller is
        `_READ_AHEAD` frames behind, which holds the playback)."""
        if self._end is not None or self._stopping.is_set():
            return
        # librealsense 2.59 calls back one frame at a time; each sensor has a thread of its own, so the lock
        # keeps the pairing and the order of hand-over whole should two ever run at once
        with self._pairing:
            try:
                for depth, color in self._pairer.add(frame.get_profile().stream_type(), frame, frame.get_timestamp()):
                    self._hand_over(self._assembler.frame(self._joiner.join(depth, color)))
            except Exception as exc:  # noqa: BLE001 -- raised to the caller, not lost in librealsense's thread
                self._hand_over(exc)

    def _hand_over(self, item) -> None:
        while not self._stopping.is_set():
            try:
                self._ahead.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def next_frame(self, timeout_s: float = 1.0) -> Frame:
        """The next recorded frame. A recording keeps no frame rate: a frame late because the machine is
        busy (reading and decoding take CPU) is waited for, not taken for a lost camera; only a recording
        that delivers nothing for `_FRAME_TIMEOUT_S` is lost. `timeout_s`, a live camera's, is the least
        wait."""
        if self._ahead is None:
            raise CameraError(f"{self.description} is not started")
        if self._end is not None:
            raise self._end  # the end stays the end for every later call
        wait_s = max(timeout_s, _FRAME_TIMEOUT_S)
        deadline = time.monotonic() + wait_s
        while True:
            try:
                item = self._ahead.get(timeout=_END_POLL_S)
            except queue.Empty:
                item = self._after_empty_wait(deadline, wait_s)
            if isinstance(item, Exception):
                self._end = item  # the end, or what the playback thread met: no frame comes after it
                raise item
            if item is not None:
                self._played = True
                return item

    def _after_empty_wait(self, deadline: float, wait_s: float):
        """What an empty wait means: the end of the recording (RecordingEnded, returned), a frame handed
        over as the playback stopped, or nothing yet (None); CameraLost past the deadline."""
        status = self._playback.current_status()
        self._played |= status == rs.playback_status.playing
        # right after start the playback may still report stopped: only a playback that has played has ended
        if status == rs.playback_status.stopped and (self._played or time.monotonic() >= self._started + _START_S):
            try:
                return self._ahead.get_nowait()  # handed over before the playback stopped
            except queue.Empty:
                self._pairer.finish()
                return RecordingEnded(f"{self.path}: end of recording after {self._assembler.delivered} frames",
                                      self._unpaired_note())
        if time.monotonic() >= deadline:
            raise CameraLost(self.description, wait_s)
        return None

    def _unpaired_note(self) -> str:
        """What the operator needs to know of frames that found no partner (streams on different clocks,
        a stream that stopped recording), or ""."""
        n = self._pairer.unpaired_depth
        if n == 0:
            return ""
        return (f"; {n} depth frame{'s' if n != 1 else ''} found no colour frame within "
                f"{self._pairer.tolerance_ms:.1f} ms of its timestamp")

    def stop(self) -> None:
        self._stopping.set()  # a callback waiting to hand a frame over returns
        for sensor in self._sensors:
            for step in (sensor.stop, sensor.close):
                try:
                    step()
                except RuntimeError:
                    pass  # the playback stopped it at the end of the file
        self._sensors = []
        self._device = self._playback = self._joiner = self._ahead = None

    def probe(self) -> None:
        """Open the recording and close it again: a file that cannot be played fails now, before a job starts."""
        self.start()
        self.stop()


def _stream_profiles(device: rs.device) -> dict:
    """{stream: (sensor, profile)} of the recording's depth and colour streams (the first of each)."""
    found = {}
    for sensor in device.query_sensors():
        for profile in sensor.get_stream_profiles():
            kind = profile.stream_type()
            if kind in _STREAMS and kind not in found:
                found[kind] = (sensor, profile)
    missing = [name for kind, name in _STREAMS.items() if kind not in found]
    if missing:
        raise CameraError(f"no {' and no '.join(missing)} stream")
    return found
