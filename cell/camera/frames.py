"""From a librealsense frameset to a `cell.values.Frame`: the per-frame step every source shares.

With processing "librealsense" the frameset first goes through the thesis's
chain (4.1): `hole_filling_filter` mode 0, "fill from left", then
`align(rs.stream.color)`. The pixels are then copied out of librealsense's
frame pool, so the frames can be released at once and the device never
starves for buffers while the tracker holds a `Frame`. A yuyv colour frame is
kept as it came and converted to BGR by librealsense's `yuy_decoder`
(`cell/camera/yuyv.py`).
"""

from __future__ import annotations

import cv2
import numpy as np
import pyrealsense2 as rs

from cell.camera.geometry import CameraGeometry
from cell.camera.source import CameraError
from cell.camera.yuyv import decode_frame, yuyv_pixels, yuyv_size_problem
from cell.values import Frame

#: librealsense hole-filling mode 0: fill a hole with the pixel to its left (thesis 4.1).
HOLE_FILL_FROM_LEFT = 0

_TO_BGR = {rs.format.rgb8: cv2.COLOR_RGB2BGR, rs.format.bgr8: None}
#: The colour formats a stream may deliver: the imager's own (yuyv) or librealsense's conversions of it.
COLOR_FORMATS = (rs.format.yuyv, *_TO_BGR)


def thesis_chain() -> tuple[rs.filter, rs.align]:
    """The processing blocks of thesis 4.1, in the order they run."""
    return rs.hole_filling_filter(HOLE_FILL_FROM_LEFT), rs.align(rs.stream.color)


class FrameAssembler:
    """Numbers, processes and converts the framesets of one stream session.

    `sensor_geometry` is the geometry the device reports; `geometry` the one
    of the delivered frames. Dropped frames are counted from gaps in the depth
    frame numbers, which a device increments once per captured frame.
    """

    def __init__(self, sensor_geometry: CameraGeometry, processing: str, color_format: rs.format):
        if color_format not in COLOR_FORMATS:
            raise CameraError(f"colour stream format {color_format.name} is not supported (yuyv, rgb8 or bgr8)")
        self.yuyv = color_format == rs.format.yuyv
        color = sensor_geometry.color_intrinsics
        problem = yuyv_size_problem(color.width, color.height) if self.yuyv else None
        if problem:
            raise CameraError(f"colour stream {color.width}x{color.height} yuyv: {problem}")
        self._decoder = rs.yuy_decoder() if self.yuyv else None
        self._to_bgr = _TO_BGR.get(color_format)
        self.aligned = processing == "librealsense"
        self.geometry = sensor_geometry.aligned() if self.aligned else sensor_geometry
        self._chain = thesis_chain() if self.aligned else ()
        self.delivered = 0
        self.dropped = 0
        self._last_number: int | None = None

    def frame(self, frameset: rs.composite_frame) -> Frame:
        """Convert one frameset holding a depth and a colour frame."""
        raw_depth = frameset.get_depth_frame()
        number = raw_depth.get_frame_number()
        if self._last_number is not None and number > self._last_number + 1:
            self.dropped += number - self._last_number - 1
        self._last_number = number
        timestamp_ms = raw_depth.get_timestamp()
        for block in self._chain:
            frameset = block.process(frameset).as_frameset()
        color_frame = frameset.get_color_frame()
        color_yuyv = None
        if self.yuyv:
            color_yuyv, color_bgr = yuyv_pixels(color_frame), decode_frame(self._decoder, color_frame)
        else:
            color = np.asanyarray(color_frame.get_data())
            color_bgr = cv2.cvtColor(color, self._to_bgr) if self._to_bgr is not None else color.copy()
        depth_z16 = np.array(frameset.get_depth_frame().get_data(), dtype=np.uint16, copy=True)
        g = self.geometry
        out = Frame(
            index=self.delivered, timestamp_ms=float(timestamp_ms), color_bgr=color_bgr, depth_z16=depth_z16,
            depth_scale_m=g.depth_scale_m, color_intrinsics=g.color_intrinsics,
            depth_intrinsics=g.depth_intrinsics, depth_to_color=g.depth_to_color, depth_aligned=self.aligned,
            color_yuyv=color_yuyv,
        )
        self.delivered += 1
        return out
