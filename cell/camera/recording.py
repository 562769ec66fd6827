"""Playback of a RealSense recording (.bag, ROS 1; .db3, ROS 2) through `rs.pipeline`.

Playback is not real time: librealsense reads the next frame only when the
consumer has taken the previous one, so a slow tracker sees every recorded
frame, and a replay runs as fast as the tracker does. Reading and decoding a
frame takes several milliseconds, so a thread of the camera's own reads ahead
(a few frames, bounded): the caller's `next_frame` only takes the next one, and
waits for it as long as the reading thread may (a busy machine delays a frame,
it does not lose it).
"""

from __future__ import annotations

import queue
import threading
import time
from pathlib import Path

import pyrealsense2 as rs

from cell.camera.pipeline import PipelineCamera
from cell.camera.source import CameraError, CameraLost, RecordingEnded, RecordingError
from cell.values import Frame

RECORDING_SUFFIXES = (".bag", ".db3")
#: How often to look whether playback has stopped while waiting for a frame.
_END_POLL_S = 0.02
#: Frames read ahead of the caller, at most (an 848x480 frame is 2 MB).
_READ_AHEAD = 3
#: The reading thread's wait for one frame; a recording that delivers nothing for this long is lost.
_READ_TIMEOUT_S = 10.0
#: The caller's longest wait for the next frame: the reading thread reports a recording that delivers nothing
#: (CameraLost after _READ_TIMEOUT_S) within it.
_HAND_OVER_TIMEOUT_S = _READ_TIMEOUT_S + 1.0
#: How long a playback that has not begun playing yet may report "stopped" before that means an empty recording.
_START_S = 2.0


class RecordingCamera(PipelineCamera):
    """Frames of a recorded depth + colour session, in order, each exactly once."""

    def __init__(self, path: str | Path, processing: str = "raw"):
        super().__init__(processing)
        self.path = Path(path)
        if self.path.suffix.lower() not in RECORDING_SUFFIXES:
            raise RecordingError(str(self.path), f"a recording ends in {' or '.join(RECORDING_SUFFIXES)}")
        self._playback: rs.playback | None = None
        self._ahead: queue.Queue | None = None
        self._reader: threading.Thread | None = None
        self._stopping = threading.Event()

    @property
    def description(self) -> str:
        device = f" of {self._device_name}" if self._device_name else ""
        return f"recording {self.path.name}{device}, {self.processing} depth"

    def _configure(self, config: rs.config) -> None:
        if not self.path.is_file():
            raise RecordingError(str(self.path), "no such recording")
        config.enable_device_from_file(str(self.path), repeat_playback=False)
        config.enable_stream(rs.stream.depth)
        config.enable_stream(rs.stream.color)

    def _before_start(self, pipeline: rs.pipeline, config: rs.config) -> None:
        # The pipeline reuses the device its config resolved, so real time is off
        # before the first frame is read; switched off after start, the first
        # frames would already be played at the recorded rate and could be lost.
        playback = config.resolve(rs.pipeline_wrapper(pipeline)).get_device().as_playback()
        playback.set_real_time(False)
        self._playback = playback

    def _start_failed(self, reason: str) -> CameraError:
        return RecordingError(str(self.path), f"not a playable RealSense recording with depth and colour ({reason})")

    def _wait(self, timeout_s: float) -> rs.composite_frame:
        deadline = time.monotonic() + timeout_s
        while True:
            ok, frames = self._pipeline.try_wait_for_frames(max(1, int(_END_POLL_S * 1000)))
            if ok:
                self._played = True
                return frames
            status = self._playback.current_status()
            self._played |= status == rs.playback_status.playing
            # right after start the playback may still report stopped: only a playback that has played has ended
            if status == rs.playback_status.stopped and (self._played or time.monotonic() >= self._started + _START_S):
                frames = self._pipeline.poll_for_frames()  # a last frame may have landed meanwhile
                if frames:
                    return frames
                raise RecordingEnded(f"{self.path}: end of recording after {self._assembler.delivered} frames")
            if time.monotonic() >= deadline or self._stopping.is_set():
                raise CameraLost(self.description, timeout_s)

    def start(self) -> None:
        super().start()
        self._started, self._played = time.monotonic(), False
        self._stopping.clear()
        self._ahead = queue.Queue(maxsize=_READ_AHEAD)
        self._reader = threading.Thread(target=self._read_ahead, name=f"recording {self.path.name}", daemon=True)
        self._reader.start()

    def _read_ahead(self) -> None:
        """The reading thread: frames (or the error that ended the recording) into the queue, in order."""
        while not self._stopping.is_set():
            try:
                item = self._assembler.frame(self._wait(_READ_TIMEOUT_S))
            except CameraError as exc:
                item = exc
            while not self._stopping.is_set():
                try:
                    self._ahead.put(item, timeout=0.1)
                    break
                except queue.Full:
                    continue
            if isinstance(item, CameraError):
                return

    def next_frame(self, timeout_s: float = 1.0) -> Frame:
        """The next recorded frame. A recording keeps no frame rate: a frame late because the machine is
        busy (reading and decoding take CPU) is waited for, not taken for a lost camera; only the reading
        thread's own timeout ends a recording that delivers nothing. `timeout_s`, a live camera's, is the
        least wait."""
        if self._ahead is None:
            raise CameraError(f"{self.description} is not started")
        wait_s = max(timeout_s, _HAND_OVER_TIMEOUT_S)
        try:
            item = self._ahead.get(timeout=wait_s)
        except queue.Empty:
            raise CameraLost(self.description, wait_s) from None
        if isinstance(item, CameraError):
            self._ahead.put(item)  # the end stays the end for every later call
            raise item
        return item

    def stop(self) -> None:
        self._stopping.set()
        if self._reader is not None:
            self._reader.join()
            self._reader = None
        self._ahead = None
        super().stop()
        self._playback = None

    def probe(self) -> None:
        """Open the recording and close it again: a file that cannot be played fails now, before a job starts."""
        self.start()
        self.stop()
