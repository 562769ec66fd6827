"""The synthetic D435i delivers exactly what its renderer drew (colour as an imager's YUYV of it), through a
librealsense software device."""

import math
import threading
import time

import numpy as np
import pytest
from camera_helpers import (FPS, assert_delivered, assert_frame_geometry, os_thread_count, settled_thread_count,
                            synthetic)

from cell.camera import CameraError, CameraLost, Faults, RecordingCamera


def take(camera, count, timeout_s=1.0):
    return [camera.next_frame(timeout_s) for _ in range(count)]


def test_raw_frames_are_the_rendered_pixels_bit_for_bit(small_geometry, scene):
    with synthetic(small_geometry, scene) as camera:
        frames = take(camera, 12)
    assert scene.calls == [(n, n / FPS) for n in range(12)]
    for n, frame in enumerate(frames):
        color_bgr, depth_z16 = scene.images(n)
        assert frame.index == n
        assert frame.timestamp_ms == pytest.approx(n * 1000 / FPS, abs=1e-9)
        assert not frame.depth_aligned
        assert frame.color_bgr.shape == (60, 80, 3) and frame.depth_z16.shape == (48, 64)
        assert_delivered(frame, color_bgr)
        np.testing.assert_array_equal(frame.depth_z16, depth_z16)
    assert camera.frames_dropped == 0


def test_geometry_round_trips_through_the_device(small_geometry, scene):
    camera = synthetic(small_geometry, scene)
    with camera:
        frame = camera.next_frame()
        assert_frame_geometry(camera, small_geometry)  # read back from the device's profiles
    assert_frame_geometry(frame, small_geometry)


def test_frames_own_their_pixels_even_when_the_renderer_reuses_its_buffers(small_geometry, scene):
    color_buffer, depth_buffer = (np.empty_like(image) for image in scene.images(0))

    def render_in_place(frame_number, t_s):
        color_buffer[...], depth_buffer[...] = scene.images(frame_number)
        return color_buffer, depth_buffer

    with synthetic(small_geometry, render_in_place) as camera:
        frames = take(camera, 4)
    color_buffer[...], depth_buffer[...] = 0, 0
    for n, frame in enumerate(frames):
        assert_delivered(frame, scene.images(n)[0])
        np.testing.assert_array_equal(frame.depth_z16, scene.images(n)[1])


@pytest.mark.parametrize("which, image, needs", [
    ("colour", np.zeros((60, 80), np.uint8), r"\(60, 80, 3\) uint8"),
    ("colour", np.zeros((60, 80, 3), np.float32), r"\(60, 80, 3\) uint8"),
    ("depth", np.zeros((60, 80), np.uint16), r"\(48, 64\) uint16"),
    ("depth", [[0]], r"\(48, 64\) uint16"),
])
def test_a_render_of_the_wrong_shape_or_type_is_named(small_geometry, scene, which, image, needs):
    def render(frame_number, t_s):
        color_bgr, depth_z16 = scene.images(frame_number)
        return (image, depth_z16) if which == "colour" else (color_bgr, image)

    with synthetic(small_geometry, render) as camera:
        with pytest.raises(CameraError, match=f"render returned a {which} image of .*needs {needs}"):
            camera.next_frame()


def test_camera_lost_once_the_device_stops(small_geometry, scene):
    with synthetic(small_geometry, scene, faults=Faults(stop_after_frames=3)) as camera:
        take(camera, 3)
        started = time.monotonic()
        with pytest.raises(CameraLost) as lost:
            camera.next_frame(timeout_s=0.3)
        assert time.monotonic() - started >= 0.3
        assert str(lost.value) == f"no frame from {camera.description} for 0.3 s"
        with pytest.raises(CameraLost):
            camera.next_frame(timeout_s=0.05)


def test_a_stall_longer_than_the_timeout_is_lost_then_streaming_resumes(small_geometry, scene):
    with synthetic(small_geometry, scene, faults=Faults(stall_after_frames=2, stall_s=0.3)) as camera:
        take(camera, 2)
        started = time.monotonic()
        with pytest.raises(CameraLost):
            camera.next_frame(timeout_s=0.1)
        frame = camera.next_frame(timeout_s=1.0)
        assert time.monotonic() - started >= 0.3
        assert frame.index == 2
        assert_delivered(frame, scene.images(2)[0])


def test_realtime_paces_to_the_frame_rate(small_geometry, scene):
    camera = synthetic(small_geometry, scene, realtime=True)
    before_s = time.monotonic()
    with camera:
        after_s = time.monotonic()  # the camera's clock started between before_s and after_s
        asked_s, got_s, frames = [], [], []
        for _ in range(7):
            asked_s.append(time.monotonic())
            frames.append(camera.next_frame(1.0))
            got_s.append(time.monotonic())
    numbers = [round(f.timestamp_ms * FPS / 1000) for f in frames]
    assert [f.timestamp_ms for f in frames] == pytest.approx([n * 1000 / FPS for n in numbers])
    previous = -1
    for number, asked, got in zip(numbers, asked_s, got_s):
        # never delivered before it is captured (n / fps after start) ...
        assert got - before_s >= number / FPS - 1e-6
        # ... and it is the next frame, or the latest captured when the consumer asks late (a loaded machine
        # can hold a consumer up; a fast one gets every frame)
        earliest = max(previous + 1, math.floor((asked - after_s) * FPS))
        latest = max(previous + 1, math.floor((got - before_s) * FPS))
        assert earliest <= number <= latest
        previous = number
    assert camera.frames_dropped == numbers[-1] - numbers[0] - 6  # counted from the first frame delivered


def test_realtime_drops_the_frames_a_slow_consumer_misses(small_geometry, scene):
    with synthetic(small_geometry, scene, realtime=True) as camera:
        frames = []
        for _ in range(4):
            frames.append(camera.next_frame())
            time.sleep(4 / FPS)
    numbers = [round(f.timestamp_ms * FPS / 1000) for f in frames]
    assert [f.index for f in frames] == [0, 1, 2, 3]
    assert all(later - earlier >= 4 for earlier, later in zip(numbers, numbers[1:]))
    assert camera.frames_dropped == sum(later - earlier - 1 for earlier, later in zip(numbers, numbers[1:]))
    for number, frame in zip(numbers, frames):  # the frame delivered is the one captured at its time
        assert_delivered(frame, scene.images(number)[0])


def test_lifecycle_errors_are_named_and_stop_is_idempotent(small_geometry, scene):
    camera = synthetic(small_geometry, scene)
    camera.stop()  # before start: nothing to do
    with pytest.raises(CameraError, match="is not started"):
        camera.next_frame()
    camera.start()
    with pytest.raises(CameraError, match="is already started"):
        camera.start()
    camera.next_frame()
    camera.stop()
    camera.stop()
    with pytest.raises(CameraError, match="is not started"):
        camera.next_frame()
    with pytest.raises(CameraError, match="processing 'smooth' is not one of: raw, librealsense"):
        synthetic(small_geometry, scene, processing="smooth")
    with pytest.raises(CameraError, match="run.bag: librealsense records .db3 files"):
        synthetic(small_geometry, scene, record_to="run.bag")


def test_no_thread_is_left_behind(small_geometry, scene, tmp_path):
    python_threads, os_threads = threading.active_count(), settled_thread_count()
    for options in ({}, {"processing": "librealsense"}, {"record_to": tmp_path / "run.db3"}):
        camera = synthetic(small_geometry, scene, **options)
        with pytest.raises(ZeroDivisionError), camera:
            take(camera, 3)
            assert os_thread_count() > os_threads  # librealsense streams on threads of its own
            1 / 0  # the context manager stops the camera on the way out
        camera.stop()
    with RecordingCamera(tmp_path / "run.db3") as camera:
        take(camera, 3)
    assert threading.active_count() == python_threads
    assert settled_thread_count() == os_threads
