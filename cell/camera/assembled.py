"""Sources whose framesets come from a librealsense device (a connected RealSense, a recording):
what they deliver is known once the device has started and its `FrameAssembler` exists."""

from __future__ import annotations

import pyrealsense2 as rs

from cell.camera.frames import FrameAssembler
from cell.camera.geometry import CameraGeometry
from cell.camera.source import CameraError, CameraSource


class AssembledCamera(CameraSource):
    """The geometry, colour format and drop count of a started device's frames."""

    def __init__(self, processing: str = "raw"):
        super().__init__(processing)
        self._assembler: FrameAssembler | None = None

    @property
    def geometry(self) -> CameraGeometry:
        if self._assembler is None:
            raise CameraError(f"{self.description}: the stream geometry is known once the camera has started")
        return self._assembler.geometry

    @property
    def frames_dropped(self) -> int:
        return self._assembler.dropped if self._assembler is not None else 0

    @property
    def delivers_yuyv(self) -> bool:
        if self._assembler is None:
            raise CameraError(f"{self.description}: the colour format is known once the camera has started "
                              "(or been probed)")
        return self._assembler.yuyv


def device_info(device: rs.device, field: rs.camera_info) -> str:
    """A camera_info field, or "" where the device does not report it."""
    return device.get_info(field) if device.supports(field) else ""
