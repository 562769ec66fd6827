"""The camera interface every source implements, and the errors it raises.

A source delivers `cell.values.Frame`s as a D435i does: colour the imager's
YUYV bytes and librealsense's BGR conversion of them (a recording's rgb8 or
bgr8 stream: BGR only), depth the raw z16 image in the depth sensor's own grid
(`processing="raw"`), or, with `processing="librealsense"`, hole-filled from
the left and aligned to the colour grid by librealsense itself (thesis 4.1).
"""

from __future__ import annotations

import abc

from cell.camera.geometry import CameraGeometry
from cell.values import Extrinsics, Frame, Intrinsics

#: "raw": depth as the sensor delivers it; "librealsense": hole_filling_filter(0) + align to colour.
PROCESSING_MODES = ("raw", "librealsense")


class CameraError(RuntimeError):
    """Any camera fault; `str()` is the operator's message."""

    component = "camera"  # what the operator's fault sentence names


class NoCameraFound(CameraError):
    """No RealSense device is connected (or none with the requested serial)."""


class CameraLost(CameraError):
    """The camera delivered no frame within the timeout."""

    def __init__(self, description: str, timeout_s: float):
        self.description, self.timeout_s = description, timeout_s
        super().__init__(f"no frame from {description} for {timeout_s:.1f} s")


class RecordingError(CameraError):
    """A recording is missing, unreadable, or lacks a stream the cell needs."""

    def __init__(self, path: str, reason: str):
        self.path, self.reason = str(path), reason
        super().__init__(f"{path}: {reason}")


class RecordingEnded(CameraError):
    """Playback reached the end of the recording; `detail` ("" or "; ...") says what of it was not played."""

    def __init__(self, message: str, detail: str = ""):
        self.detail = detail
        super().__init__(message + detail)


def check_processing(processing: str) -> str:
    if processing not in PROCESSING_MODES:
        raise CameraError(f"processing {processing!r} is not one of: {', '.join(PROCESSING_MODES)}")
    return processing


class CameraSource(abc.ABC):
    """One RGB-D camera: `start()`, `next_frame(timeout_s)` repeatedly, `stop()`.

    The geometry properties describe the frames the source delivers: with
    `processing="librealsense"` the depth intrinsics are the colour intrinsics
    and `depth_to_color` is the identity, since depth was aligned to colour.
    They are known once the source has started (a synthetic one knows them
    from the beginning). Use as a context manager to have `stop()` always run.
    """

    def __init__(self, processing: str = "raw"):
        self.processing = check_processing(processing)

    @abc.abstractmethod
    def start(self) -> None:
        """Open the device or file and start streaming."""

    @abc.abstractmethod
    def next_frame(self, timeout_s: float = 1.0) -> Frame:
        """The next synchronised frame; CameraLost after `timeout_s` without one."""

    @abc.abstractmethod
    def stop(self) -> None:
        """Stop streaming and release the device; calling it again does nothing."""

    @property
    @abc.abstractmethod
    def description(self) -> str:
        """One line for the dashboard and for error messages."""

    @property
    @abc.abstractmethod
    def geometry(self) -> CameraGeometry:
        """The geometry of the delivered frames; CameraError before the source knows it."""

    @property
    @abc.abstractmethod
    def frames_dropped(self) -> int:
        """Frames the device produced that this consumer never received."""

    @property
    @abc.abstractmethod
    def delivers_yuyv(self) -> bool:
        """Whether the frames carry the colour imager's YUYV bytes (`Frame.color_yuyv`).

        A log is set up for the colour it will hold before the first frame: a
        live or synthetic camera knows this from the start, a recording once it
        has been started or probed (CameraError before).
        """

    @property
    def color_intrinsics(self) -> Intrinsics:
        return self.geometry.color_intrinsics

    @property
    def depth_intrinsics(self) -> Intrinsics:
        return self.geometry.depth_intrinsics

    @property
    def depth_to_color(self) -> Extrinsics:
        return self.geometry.depth_to_color

    @property
    def depth_scale_m(self) -> float:
        return self.geometry.depth_scale_m

    def __enter__(self) -> "CameraSource":
        self.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self.stop()
