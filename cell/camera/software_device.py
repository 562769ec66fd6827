"""A librealsense software device shaped like a D435i: a depth (z16) and a colour (yuyv) sensor.

Frames are injected with `on_video_frame` and come back through an `rs.syncer`,
the matcher a real device's pipeline uses, so a synthetic frame carries
stream profiles, intrinsics, extrinsics, depth units, frame numbers and
timestamps as a device's do and goes through the same processing blocks.
Optionally the device is wrapped in an `rs.recorder`, which writes every
injected frame to a .db3 file (replacing an existing one; librealsense 2.59
records .db3 only, and plays back .bag and .db3).

Two librealsense behaviours shape this module (pyrealsense2 2.59):
- the syncer emits the very first depth and colour frames in separate
  framesets (it learns of each stream from its first frame), and may do so
  again after a jump in timestamps; such halves are joined here into one
  frameset (`cell.camera.pairing.FramesetJoiner`);
- the syncer pairs reliably when the timestamps start near 0 ms (or at wall
  clock milliseconds), so the device's clock starts at 0 ms with frame 0.
The `pixels` setter of `software_video_frame` copies the buffer it is given
and frees the copy when librealsense releases the frame, so the caller's
arrays need not outlive `inject`.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pyrealsense2 as rs

from cell.camera.geometry import CameraGeometry, extrinsics_to_rs, intrinsics_to_rs
from cell.camera.pairing import FramesetJoiner
from cell.values import Intrinsics

DEVICE_NAME = "Intel RealSense D435i (synthetic)"
#: Framesets the syncer may hold before the oldest is dropped: both halves of a split pair fit.
_SYNCER_QUEUE = 4
_DEPTH, _COLOR = rs.stream.depth, rs.stream.color
#: Bytes a pixel of the colour formats a device may stream: the D435i imager's yuyv, or librealsense's rgb8 of it
#: (what a camera asked for rgb8 delivers, and recordings of one hold).
_COLOR_BYTES = {rs.format.yuyv: 2, rs.format.rgb8: 3}


def video_stream(kind: rs.stream, fmt: rs.format, bpp: int, uid: int, intrinsics: Intrinsics,
                  fps: int) -> rs.video_stream:
    stream = rs.video_stream()
    stream.type, stream.index, stream.uid = kind, 0, uid
    stream.width, stream.height, stream.fps = intrinsics.width, intrinsics.height, fps
    stream.bpp, stream.fmt = bpp, fmt
    stream.intrinsics = intrinsics_to_rs(intrinsics)
    return stream


def software_frame(profile: rs.stream_profile, frame_number: int, timestamp_ms: float, pixels: np.ndarray,
                   depth_units_m: float | None = None) -> rs.software_video_frame:
    """One frame of a software sensor's video stream, stamped on the device's hardware clock."""
    frame = rs.software_video_frame()
    frame.pixels = pixels
    frame.bpp = pixels.itemsize * (pixels.shape[2] if pixels.ndim == 3 else 1)
    frame.stride = pixels.strides[0]
    frame.timestamp = float(timestamp_ms)
    frame.domain = rs.timestamp_domain.hardware_clock
    frame.frame_number = int(frame_number)
    frame.profile = profile.as_video_stream_profile()
    if depth_units_m is not None:
        frame.depth_units = depth_units_m
    return frame


class SoftwareRgbd:
    """A depth + colour software device streaming into a syncer; `close()` releases it."""

    def __init__(self, geometry: CameraGeometry, fps: int, serial: str, record_to: str | Path | None = None,
                 record_compressed: bool = True, color_format: rs.format = rs.format.yuyv):
        self.geometry, self.fps = geometry, int(fps)
        device = rs.software_device()
        device.register_info(rs.camera_info.name, DEVICE_NAME)
        device.register_info(rs.camera_info.serial_number, serial)
        device.register_info(rs.camera_info.product_line, "D400")
        depth_sensor = device.add_sensor("Stereo Module")
        color_sensor = device.add_sensor("RGB Camera")
        self.depth_profile = depth_sensor.add_video_stream(
            video_stream(_DEPTH, rs.format.z16, 2, 0, geometry.depth_intrinsics, self.fps))
        self.color_profile = color_sensor.add_video_stream(
            video_stream(_COLOR, color_format, _COLOR_BYTES[color_format], 1, geometry.color_intrinsics, self.fps))
        depth_sensor.add_read_only_option(rs.option.depth_units, float(geometry.depth_scale_m))
        self.depth_profile.register_extrinsics_to(self.color_profile, extrinsics_to_rs(geometry.depth_to_color))
        self._device = device
        # librealsense's recorder compresses the images losslessly by default; playing such a file back decodes
        # them (12 to 14 ms of CPU a 848x480 frame here, against 1.5 to 1.9 ms uncompressed: docs/supervisor.md)
        self._recorder = rs.recorder(str(record_to), device, bool(record_compressed)) if record_to is not None else None
        self._injectors = (depth_sensor, color_sensor)
        self._syncer = rs.syncer(_SYNCER_QUEUE)
        self._halves: dict = {}
        self._joiner = FramesetJoiner()
        # Streaming through the recorder's sensors is what makes it write the frames.
        self._streaming = list((self._recorder or device).query_sensors())
        for sensor in self._streaming:
            sensor.open(sensor.get_stream_profiles()[0])
            sensor.start(self._syncer)

    def depth_scale_m(self) -> float:
        """The depth unit as the device reports it (librealsense stores it as a float32)."""
        return self._device.first_depth_sensor().get_depth_scale()

    def inject(self, frame_number: int, timestamp_ms: float, color: np.ndarray, depth_z16: np.ndarray) -> None:
        """Hand one depth and one colour image (C-contiguous, stream-sized; yuyv colour (H, W, 2)) to the sensors."""
        self.inject_depth(frame_number, timestamp_ms, depth_z16)
        self.inject_color(frame_number, timestamp_ms, color)

    def inject_depth(self, frame_number: int, timestamp_ms: float, depth_z16: np.ndarray) -> None:
        """Hand one depth image to the depth sensor (a device's streams arrive on their own)."""
        self._inject(self._injectors[0], self.depth_profile, frame_number, timestamp_ms, depth_z16)

    def inject_color(self, frame_number: int, timestamp_ms: float, color: np.ndarray) -> None:
        """Hand one colour image to the colour sensor."""
        self._inject(self._injectors[1], self.color_profile, frame_number, timestamp_ms, color)

    def _inject(self, sensor, profile, frame_number: int, timestamp_ms: float, pixels: np.ndarray) -> None:
        units = float(self.geometry.depth_scale_m) if profile is self.depth_profile else None
        sensor.on_video_frame(software_frame(profile, frame_number, timestamp_ms, pixels, units))

    def collect(self, frame_number: int, timeout_s: float) -> rs.composite_frame | None:
        """The frameset of `frame_number`, or None if the syncer gave none within the timeout."""
        self._halves.clear()
        deadline = time.monotonic() + timeout_s
        while (remaining_ms := int((deadline - time.monotonic()) * 1000)) > 0:
            ok, frameset = self._syncer.try_wait_for_frames(remaining_ms)
            if not ok:
                break
            frames = list(frameset)
            if len(frames) == 2 and all(f.get_frame_number() == frame_number for f in frames):
                return frameset
            for frame in frames:
                if frame.get_frame_number() == frame_number:
                    self._halves[frame.get_profile().stream_type()] = frame
            if len(self._halves) == 2:
                depth, color = self._halves[_DEPTH], self._halves[_COLOR]
                self._halves.clear()
                return self._joiner.join(depth, color, max(remaining_ms, 1))
        return None

    def close(self) -> None:
        """Stop and close the sensors; a recording is complete once this returns."""
        for sensor in self._streaming:
            sensor.stop()
            sensor.close()
        self._joiner = self._syncer = None
        self._streaming, self._injectors = [], ()
        self._halves.clear()
        # The recorder writes the end of its file when the last reference to it goes.
        self._recorder = self._device = None
