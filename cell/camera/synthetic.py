"""A synthetic D435i: frames drawn by a render callable, delivered through librealsense.

`render(frame_number, t_s)` draws the scene at simulated time `t_s` (seconds
since the camera started, `frame_number / fps`) and returns `(color_bgr,
depth_z16)`: an (H, W, 3) uint8 BGR image in the colour grid and an (h, w)
uint16 image in the depth grid, in units of `depth_scale_m`. The colour goes
into the device as the YUYV a D435i's imager sends (`bgr_to_yuyv`: the chroma of
each pixel pair shared), the images come out as a real device's frames would,
and the colour the tracker sees is librealsense's conversion of that YUYV.

Pacing: with `realtime=True` frame n is captured at `start + n / fps` on the
wall clock; a consumer slower than `fps` gets the latest captured frame and
the ones it missed count in `frames_dropped`, as with a D435i. With
`realtime=False` every frame is rendered when asked for, as fast as consumed.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pyrealsense2 as rs

from cell.camera.frames import FrameAssembler
from cell.camera.geometry import CameraGeometry, geometry_from_profiles
from cell.camera.software_device import SoftwareRgbd
from cell.camera.source import CameraError, CameraLost, CameraSource
from cell.camera.yuyv import bgr_to_yuyv, yuyv_size_problem
from cell.values import Extrinsics, Frame, Intrinsics

RenderFn = Callable[[int, float], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Faults:
    """Device faults to rehearse the supervisor's reactions (counts are delivered frames).

    `stop_after_frames`: the device goes silent for good after that many frames.
    `stall_after_frames`, `stall_s`: after that many frames it is silent once for
    `stall_s` seconds, then streams again.
    """

    stop_after_frames: int | None = None
    stall_after_frames: int | None = None
    stall_s: float = 0.0


class SyntheticCamera(CameraSource):
    """A software-device D435i fed by `render`; see the module docstring."""

    def __init__(self, color_intrinsics: Intrinsics, depth_intrinsics: Intrinsics, depth_to_color: Extrinsics,
                 depth_scale_m: float, fps: int, render: RenderFn, processing: str = "raw",
                 record_to: str | Path | None = None, *, realtime: bool = True, faults: Faults = Faults(),
                 serial: str = "SIM-D435I", record_compressed: bool = True):
        super().__init__(processing)
        if not fps > 0:
            raise CameraError(f"fps must be positive, got {fps}")
        if not depth_scale_m > 0:
            raise CameraError(f"depth_scale_m must be positive, got {depth_scale_m}")
        problem = yuyv_size_problem(color_intrinsics.width, color_intrinsics.height)
        if problem:  # the imager sends YUYV
            c = color_intrinsics
            raise CameraError(f"a synthetic D435i of {c.width}x{c.height} colour: {problem}")
        if record_to is not None and Path(record_to).suffix != ".db3":
            raise CameraError(f"record_to {record_to}: librealsense records .db3 files")
        self._sensor_geometry = CameraGeometry(color_intrinsics, depth_intrinsics, depth_to_color,
                                               float(depth_scale_m))
        self.fps, self.render, self.realtime, self.faults, self.serial = int(fps), render, realtime, faults, serial
        self.record_to = Path(record_to) if record_to is not None else None
        self.record_compressed = bool(record_compressed)
        self._device: SoftwareRgbd | None = None
        self._assembler: FrameAssembler | None = None
        self._reset_clock()

    @classmethod
    def from_geometry(cls, geometry: CameraGeometry, fps: int, render: RenderFn, **options) -> "SyntheticCamera":
        return cls(geometry.color_intrinsics, geometry.depth_intrinsics, geometry.depth_to_color,
                   geometry.depth_scale_m, fps, render, **options)

    def _reset_clock(self) -> None:
        self._next_number = 0
        self._t0 = 0.0
        self._stall_until = 0.0
        self._stalled = False

    @property
    def description(self) -> str:
        c = self._sensor_geometry.color_intrinsics
        recording = f", recording to {self.record_to.name}" if self.record_to else ""
        return f"synthetic D435i {c.width}x{c.height} @ {self.fps} fps, {self.processing} depth{recording}"

    @property
    def geometry(self) -> CameraGeometry:
        if self._assembler is not None:
            return self._assembler.geometry
        return self._sensor_geometry.aligned() if self.processing == "librealsense" else self._sensor_geometry

    @property
    def frames_dropped(self) -> int:
        return self._assembler.dropped if self._assembler is not None else 0

    @property
    def delivers_yuyv(self) -> bool:
        return True

    def start(self) -> None:
        if self._device is not None:
            raise CameraError(f"{self.description} is already started")
        try:
            device = SoftwareRgbd(self._sensor_geometry, self.fps, self.serial, self.record_to,
                                  self.record_compressed)
        except (RuntimeError, ValueError) as exc:
            raise CameraError(f"cannot start {self.description}: {exc}") from None
        geometry = geometry_from_profiles(device.depth_profile, device.color_profile, device.depth_scale_m())
        self._assembler = FrameAssembler(geometry, self.processing, rs.format.yuyv)
        self._device = device
        self._reset_clock()
        self._t0 = time.monotonic()

    def stop(self) -> None:
        device, self._device = self._device, None
        if device is not None:
            device.close()

    def next_frame(self, timeout_s: float = 1.0) -> Frame:
        if self._device is None:
            raise CameraError(f"{self.description} is not started")
        self._wait_out_faults(timeout_s)
        number = self._due_frame_number(timeout_s)
        color_bgr, depth_z16 = self.render(number, number / self.fps)
        color_yuyv, depth_z16 = self._checked(color_bgr, depth_z16)
        self._device.inject(number, number * 1000.0 / self.fps, color_yuyv, depth_z16)
        frameset = self._device.collect(number, timeout_s)
        if frameset is None:
            raise CameraLost(self.description, timeout_s)
        self._next_number = number + 1
        return self._assembler.frame(frameset)

    def _silent_for(self, wait_s: float, timeout_s: float) -> None:
        """Wait `wait_s` for the device; CameraLost (after `timeout_s`) if that is too long."""
        if wait_s > timeout_s:
            time.sleep(timeout_s)
            raise CameraLost(self.description, timeout_s)
        if wait_s > 0:
            time.sleep(wait_s)

    def _wait_out_faults(self, timeout_s: float) -> None:
        delivered = self._assembler.delivered
        f = self.faults
        if f.stop_after_frames is not None and delivered >= f.stop_after_frames:
            self._silent_for(math.inf, timeout_s)
        if f.stall_after_frames is not None and delivered >= f.stall_after_frames and not self._stalled:
            self._stalled = True
            self._stall_until = time.monotonic() + f.stall_s
        self._silent_for(self._stall_until - time.monotonic(), timeout_s)

    def _due_frame_number(self, timeout_s: float) -> int:
        """The frame to deliver now; in real time, the latest one captured (waiting for it if need be)."""
        number = self._next_number
        if not self.realtime:
            return number
        captured = math.floor((time.monotonic() - self._t0) * self.fps)
        if captured >= number:
            return captured
        self._silent_for(self._t0 + number / self.fps - time.monotonic(), timeout_s)
        return number

    def _checked(self, color_bgr: np.ndarray, depth_z16: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Validate the render's images and convert colour to the yuyv the stream carries."""
        g = self._sensor_geometry
        _check_image("colour", color_bgr, (g.color_intrinsics.height, g.color_intrinsics.width, 3), np.uint8)
        _check_image("depth", depth_z16, (g.depth_intrinsics.height, g.depth_intrinsics.width), np.uint16)
        return bgr_to_yuyv(color_bgr), np.ascontiguousarray(depth_z16)


def _check_image(name: str, image, shape: tuple[int, ...], dtype: type) -> None:
    if not isinstance(image, np.ndarray) or image.shape != shape or image.dtype != dtype:
        got = f"{image.shape} {image.dtype}" if isinstance(image, np.ndarray) else type(image).__name__
        raise CameraError(f"render returned a {name} image of {got}; the {name} stream needs {shape} "
                          f"{np.dtype(dtype).name}")
