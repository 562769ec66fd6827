"""YUYV colour, as the D435i's colour imager sends it, and librealsense's conversion of it to BGR.

The imager's native format is YUYV (YUY2: Y0 U Y1 V, two bytes a pixel, the
chroma shared by each pair of pixels). Asked for rgb8, librealsense converts it
on the host; asked for yuyv, it hands over the imager's bytes. The cell asks for
yuyv, logs those bytes (two thirds of the BGR image, and what the sensor really
sent) and converts them itself, with librealsense's own `yuy_decoder`, both live
and when a log is read back: the same bytes give the same BGR image, bit for bit.
OpenCV's YUYV conversion rounds differently (up to 20 levels apart), so it cannot
stand in for librealsense's.

The synthetic D435i draws BGR and turns it into YUYV as an imager would
(`bgr_to_yuyv`: ITU-R BT.601 studio range, chroma averaged over each pixel pair),
the inverse of the decoder's conversion up to its rounding.
"""

from __future__ import annotations

import threading

import cv2
import numpy as np
import pyrealsense2 as rs

#: BT.601 studio range (Y 16..235, U and V 16..240), the matrix librealsense's decoder inverts, on B, G, R, 1.
_BGR_TO_YUV = np.array([[25, 129, 66, 16 * 256], [112, -74, -38, 128 * 256], [-18, -94, 112, 128 * 256]],
                       dtype=np.float32) / 256


def bgr_to_yuyv(color_bgr: np.ndarray) -> np.ndarray:
    """An (H, W, 3) uint8 BGR image (W even) as the (H, W, 2) uint8 YUYV an imager would send."""
    if color_bgr.ndim != 3 or color_bgr.shape[2] != 3 or color_bgr.dtype != np.uint8 or color_bgr.shape[1] % 2:
        raise ValueError(f"YUYV needs an (H, W, 3) uint8 image of even width, got {color_bgr.shape} {color_bgr.dtype}")
    yuv = cv2.transform(color_bgr, _BGR_TO_YUV)  # rounded and saturated to uint8
    out = np.empty(color_bgr.shape[:2] + (2,), dtype=np.uint8)
    out[..., 0] = yuv[..., 0]
    # each pair of pixels shares the mean of their chroma: U on the first byte pair, V on the second
    out[:, 0::2, 1] = (yuv[:, 0::2, 1].astype(np.uint16) + yuv[:, 1::2, 1] + 1) >> 1
    out[:, 1::2, 1] = (yuv[:, 0::2, 2].astype(np.uint16) + yuv[:, 1::2, 2] + 1) >> 1
    return out


#: librealsense's decoder converts 16 pixels at a time and leaves the pixels of a last, partial group unset: an image
#: it can decode has a multiple of 16 pixels (every D435i colour mode has: 424x240 to 1920x1080).
DECODER_PIXELS = 16


def yuyv_size_problem(width: int, height: int) -> str | None:
    """Why a `width` x `height` YUYV image cannot be decoded exactly, or None if it can."""
    if width % 2:
        return f"a YUYV image has an even width, not {width} px"
    if (width * height) % DECODER_PIXELS:
        return (f"librealsense decodes YUYV in groups of {DECODER_PIXELS} pixels, and {width}x{height} is not a "
                f"multiple of {DECODER_PIXELS}")
    return None


def yuyv_pixels(frame: rs.video_frame) -> np.ndarray:
    """A librealsense yuyv frame's bytes, copied, as (H, W, 2) uint8."""
    data = np.asanyarray(frame.get_data())
    return np.array(data.view(np.uint8).reshape(frame.get_height(), frame.get_width(), 2), copy=True)


def decode_frame(decoder: rs.yuy_decoder, frame: rs.video_frame) -> np.ndarray:
    """A yuyv frame as the (H, W, 3) uint8 BGR image librealsense's decoder makes of it (a new array)."""
    rgb = decoder.process(frame)
    return cv2.cvtColor(np.asanyarray(rgb.get_data()), cv2.COLOR_RGB2BGR)


class _BytesDecoder:
    """YUYV bytes -> BGR through a one-stream software device, so that the bytes become a librealsense frame."""

    def __init__(self, width: int, height: int):
        self.size = (width, height)
        self._device = rs.software_device()
        self._sensor = self._device.add_sensor("YUYV")
        stream = rs.video_stream()
        stream.type, stream.index, stream.uid = rs.stream.color, 0, 1
        stream.width, stream.height, stream.fps, stream.bpp, stream.fmt = width, height, 30, 2, rs.format.yuyv
        intrinsics = rs.intrinsics()
        intrinsics.width, intrinsics.height, intrinsics.fx, intrinsics.fy = width, height, 1.0, 1.0
        stream.intrinsics = intrinsics
        self._profile = self._sensor.add_video_stream(stream).as_video_stream_profile()
        self._queue = rs.frame_queue(1)
        self._sensor.open(self._profile)
        self._sensor.start(self._queue)
        self._decoder = rs.yuy_decoder()
        self._number = 0

    def bgr(self, yuyv: np.ndarray) -> np.ndarray:
        self._number += 1
        frame = rs.software_video_frame()
        frame.pixels = np.ascontiguousarray(yuyv)  # copied by librealsense
        frame.bpp, frame.stride = 2, yuyv.shape[1] * 2
        frame.timestamp, frame.frame_number = float(self._number), self._number
        frame.domain = rs.timestamp_domain.system_time
        frame.profile = self._profile
        self._sensor.on_video_frame(frame)
        return decode_frame(self._decoder, self._queue.wait_for_frame(5000).as_video_frame())


_local = threading.local()


def yuyv_to_bgr(yuyv: np.ndarray) -> np.ndarray:
    """(H, W, 2) uint8 YUYV bytes as the BGR image librealsense makes of them (what a live frame holds)."""
    if yuyv.ndim != 3 or yuyv.shape[2] != 2 or yuyv.dtype != np.uint8 or yuyv.size == 0:
        raise ValueError(f"YUYV bytes must be a non-empty (H, W, 2) uint8 array, got {yuyv.shape} {yuyv.dtype}")
    height, width = yuyv.shape[:2]
    problem = yuyv_size_problem(width, height)
    if problem:
        raise ValueError(problem)
    decoder = getattr(_local, "decoder", None)
    if decoder is None or decoder.size != (width, height):  # one device per thread and size: the sensor streams to it
        decoder = _local.decoder = _BytesDecoder(width, height)
    return decoder.bgr(yuyv)
