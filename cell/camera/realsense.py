"""A connected Intel RealSense (the cell's D435i), streamed through `rs.pipeline`.

The pipeline starts with depth z16 and colour yuyv (the imager's own format,
`cell/camera/yuyv.py`); the geometry is read from the active stream profiles and
the depth scale from the depth sensor, and each frameset goes to a
`FrameAssembler`. (A recording is played without the pipeline:
`cell.camera.recording`.)
"""

from __future__ import annotations

import pyrealsense2 as rs

from cell.camera.assembled import AssembledCamera, device_info
from cell.camera.frames import FrameAssembler
from cell.camera.geometry import geometry_from_profiles
from cell.camera.source import CameraError, CameraLost, NoCameraFound
from cell.values import Frame


class RealSenseCamera(AssembledCamera):
    """Depth z16 and colour yuyv, both at `width_px` x `height_px` and `fps`."""

    def __init__(self, width_px: int, height_px: int, fps: int, serial: str | None = None,
                 processing: str = "raw"):
        super().__init__(processing)
        self.width_px, self.height_px, self.fps, self.serial = int(width_px), int(height_px), int(fps), serial
        self._pipeline: rs.pipeline | None = None
        self._device_name = ""

    @property
    def description(self) -> str:
        name = self._device_name or "RealSense"
        serial = f" #{self.serial}" if self.serial else ""
        return f"{name}{serial} {self.width_px}x{self.height_px} @ {self.fps} fps, {self.processing} depth"

    def _configure(self, config: rs.config) -> None:
        connected = rs.context().query_devices()
        if len(connected) == 0:
            raise NoCameraFound("no RealSense camera is connected (rs.context found 0 devices); "
                                "connect the D435i or run with --camera sim")
        serials = [device_info(device, rs.camera_info.serial_number) for device in connected]
        if self.serial is not None:
            if self.serial not in serials:
                raise NoCameraFound(f"no RealSense camera with serial {self.serial} is connected "
                                    f"(connected: {', '.join(serials)})")
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.depth, self.width_px, self.height_px, rs.format.z16, self.fps)
        config.enable_stream(rs.stream.color, self.width_px, self.height_px, rs.format.yuyv, self.fps)

    @property
    def delivers_yuyv(self) -> bool:
        return True  # what `_configure` asks for

    def _start_failed(self, reason: str) -> CameraError:
        return CameraError(f"cannot start {self.description}: {reason}")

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
                pass  # already stopped by librealsense (device unplugged)
