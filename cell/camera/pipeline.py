"""Sources read through `rs.pipeline` (a connected RealSense).

A subclass configures an `rs.config`; the pipeline starts, the geometry is read
from the active stream profiles and the depth scale from the depth sensor, and
each frameset goes to a `FrameAssembler`. (A recording is played without the
pipeline: `cell.camera.recording`.)
"""

from __future__ import annotations

import abc

import pyrealsense2 as rs

from cell.camera.assembled import AssembledCamera
from cell.camera.frames import FrameAssembler
from cell.camera.geometry import geometry_from_profiles
from cell.camera.source import CameraError, CameraLost
from cell.values import Frame


class PipelineCamera(AssembledCamera):
    """Common lifecycle of the pipeline-backed sources."""

    def __init__(self, processing: str = "raw"):
        super().__init__(processing)
        self._pipeline: rs.pipeline | None = None
        self._device_name = ""

    @abc.abstractmethod
    def _configure(self, config: rs.config) -> None:
        """Select the device (or file) and the streams."""

    @abc.abstractmethod
    def _start_failed(self, reason: str) -> CameraError:
        """The error to raise when the source cannot start, for `reason`."""

    def start(self) -> None:
        if self._pipeline is not None:
            raise CameraError(f"{self.description} is already started")
        pipeline, config = rs.pipeline(), rs.config()
        self._configure(config)
        try:
            profile = pipeline.start(config)
        except RuntimeError as exc:
            raise self._start_failed(str(exc)) from None
        self._pipeline = pipeline
        try:
            device = profile.get_device()
            self._device_name = device_info(device, rs.camera_info.name)
            depth = profile.get_stream(rs.stream.depth)
            color = profile.get_stream(rs.stream.color)
            geometry = geometry_from_profiles(depth, color, device.first_depth_sensor().get_depth_scale())
            self._assembler = FrameAssembler(geometry, self.processing, color.format())
        except (RuntimeError, CameraError) as exc:
            self.stop()
            raise self._start_failed(str(exc)) from None

    def _wait(self, timeout_s: float) -> rs.composite_frame:
        ok, frames = self._pipeline.try_wait_for_frames(max(1, int(round(timeout_s * 1000))))
        if not ok:
            raise CameraLost(self.description, timeout_s)
        return frames

    def next_frame(self, timeout_s: float = 1.0) -> Frame:
        if self._pipeline is None:
            raise CameraError(f"{self.description} is not started")
        return self._assembler.frame(self._wait(timeout_s))

    def stop(self) -> None:
        pipeline, self._pipeline = self._pipeline, None
        if pipeline is not None:
            try:
                pipeline.stop()
            except RuntimeError:
                pass  # already stopped by librealsense (device unplugged, playback ended)


def device_info(device: rs.device, field: rs.camera_info) -> str:
    """A camera_info field, or "" where the device does not report it."""
    return device.get_info(field) if device.supports(field) else ""
