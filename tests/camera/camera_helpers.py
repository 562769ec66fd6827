"""Helpers of the camera tests: a small geometry, a deterministic renderer, thread counts."""

from __future__ import annotations

import gc
import os
import time

import numpy as np

from cell.camera import CameraGeometry, SyntheticCamera
from cell.camera.yuyv import bgr_to_yuyv, yuyv_to_bgr
from cell.values import Extrinsics, Intrinsics

FPS = 30


def rotation_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """A rotation with no symmetry, so a transposed convention cannot pass unnoticed."""
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return (rot_z @ rot_y @ rot_x).astype(np.float32).astype(np.float64)


def small_geometry() -> CameraGeometry:
    """Different grids and lenses for depth and colour, a skewed mount: every field matters.

    Every number is float32-exact, as librealsense stores them, so round trips compare equal.
    """
    color = Intrinsics(80, 60, 40.25, 29.75, 70.5, 71.0, "inverse_brown_conrady", (0.125, -0.0625, 0.0, 0.0, 0.0))
    depth = Intrinsics(64, 48, 31.5, 24.25, 50.0, 50.5, "brown_conrady", (0.0, 0.0, 0.0, 0.0, 0.0))
    translation_m = np.array([0.0148, -0.0005, 0.00025], dtype=np.float32).astype(np.float64)
    depth_to_color = Extrinsics(rotation_xyz(0.02, -0.03, 0.05), translation_m)
    return CameraGeometry(color, depth, depth_to_color, 0.0010000000474974513)


class RandomScene:
    """Colour noise and depth noise with holes, a different image for every frame number."""

    def __init__(self, geometry: CameraGeometry, seed: int = 7):
        self.geometry, self.seed = geometry, seed
        self.calls: list[tuple[int, float]] = []

    def images(self, frame_number: int) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng((self.seed, frame_number))
        c, d = self.geometry.color_intrinsics, self.geometry.depth_intrinsics
        color_bgr = rng.integers(0, 256, (c.height, c.width, 3), dtype=np.uint8)
        depth_z16 = rng.integers(300, 900, (d.height, d.width), dtype=np.uint16)
        depth_z16[rng.random((d.height, d.width)) < 0.1] = 0
        return color_bgr, depth_z16

    def __call__(self, frame_number: int, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        self.calls.append((frame_number, t_s))
        return self.images(frame_number)


def assert_delivered(frame, color_bgr: np.ndarray) -> None:
    """`frame` holds the synthetic imager's YUYV of the rendered `color_bgr`, and librealsense's BGR of that."""
    np.testing.assert_array_equal(frame.color_yuyv, bgr_to_yuyv(color_bgr))
    np.testing.assert_array_equal(frame.color_bgr, yuyv_to_bgr(frame.color_yuyv))


def synthetic(geometry: CameraGeometry, render, **options) -> SyntheticCamera:
    options.setdefault("realtime", False)
    return SyntheticCamera.from_geometry(geometry, FPS, render, **options)


def os_thread_count() -> int:
    return len(os.listdir("/proc/self/task"))


def settled_thread_count(within_s: float = 2.0, steady_s: float = 0.2) -> int:
    """The process's thread count once it has not changed for `steady_s`.

    librealsense threads of released objects finish a moment after the release.
    """
    gc.collect()
    deadline = time.monotonic() + within_s
    count, since = os_thread_count(), time.monotonic()
    while time.monotonic() < deadline and time.monotonic() - since < steady_s:
        time.sleep(0.01)
        if os_thread_count() != count:
            count, since = os_thread_count(), time.monotonic()
    return count


#: A recording stores the extrinsics to six decimals.
RECORDED_EXTRINSICS_ATOL = 5e-7


def assert_frame_geometry(frame, geometry: CameraGeometry, extrinsics_atol: float = 0.0) -> None:
    """The frame (or source) carries `geometry`: intrinsics and depth unit exactly."""
    assert frame.color_intrinsics == geometry.color_intrinsics
    assert frame.depth_intrinsics == geometry.depth_intrinsics
    for got, expected in ((frame.depth_to_color.rotation, geometry.depth_to_color.rotation),
                          (frame.depth_to_color.translation_m, geometry.depth_to_color.translation_m)):
        np.testing.assert_allclose(got, expected, rtol=0, atol=extrinsics_atol)
    assert frame.depth_scale_m == geometry.depth_scale_m


def assert_same_frames(got, expected) -> None:
    """A played-back sequence holds the live one's pixels, numbering and geometry, and its
    timestamps to 1 us (a recording stores them in microseconds)."""
    stamps_got = [(f.index, round(f.timestamp_ms, 3)) for f in got]
    stamps_expected = [(f.index, round(f.timestamp_ms, 3)) for f in expected]
    assert len(got) == len(expected), (stamps_got, stamps_expected)
    for a, b in zip(got, expected):
        assert (a.index, a.depth_aligned) == (b.index, b.depth_aligned)
        assert abs(a.timestamp_ms - b.timestamp_ms) < 1e-3, (stamps_got, stamps_expected)
        assert_frame_geometry(a, CameraGeometry(b.color_intrinsics, b.depth_intrinsics, b.depth_to_color,
                                                b.depth_scale_m), RECORDED_EXTRINSICS_ATOL)
        assert a.color_yuyv is not None and b.color_yuyv is not None  # the imager's bytes, recorded as they came
        np.testing.assert_array_equal(a.color_yuyv, b.color_yuyv)
        np.testing.assert_array_equal(a.color_bgr, b.color_bgr)
        np.testing.assert_array_equal(a.depth_z16, b.depth_z16)
