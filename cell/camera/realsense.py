"""A connected Intel RealSense (the cell's D435i), streamed through `rs.pipeline`."""

from __future__ import annotations

import pyrealsense2 as rs

from cell.camera.pipeline import PipelineCamera, device_info
from cell.camera.source import CameraError, NoCameraFound


class RealSenseCamera(PipelineCamera):
    """Depth z16 and colour yuyv (the imager's own format, `cell/camera/yuyv.py`), both at `width_px` x
    `height_px` and `fps`."""

    def __init__(self, width_px: int, height_px: int, fps: int, serial: str | None = None,
                 processing: str = "raw"):
        super().__init__(processing)
        self.width_px, self.height_px, self.fps, self.serial = int(width_px), int(height_px), int(fps), serial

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
