"""Recordings made with rs.recorder play back through RecordingCamera exactly as they were streamed."""

import time

import cv2
import numpy as np
import pyrealsense2 as rs
import pytest
from camera_helpers import FPS, RECORDED_EXTRINSICS_ATOL, assert_frame_geometry, assert_same_frames, synthetic

from cell.camera import CameraError, RecordingCamera, RecordingEnded, RecordingError
from cell.camera.geometry import extrinsics_to_rs
from cell.camera.software_device import SoftwareRgbd, software_frame, video_stream
from cell.camera.yuyv import bgr_to_yuyv


def record(geometry, scene, path, count, processing="raw", compressed=True):
    with synthetic(geometry, scene, processing=processing, record_to=path, record_compressed=compressed) as camera:
        return [camera.next_frame() for _ in range(count)]


def play(path, processing="raw", pause_s=0.0):
    frames = []
    with RecordingCamera(path, processing=processing) as camera:
        with pytest.raises(RecordingEnded, match="end of recording after"):
            while True:
                frames.append(camera.next_frame(timeout_s=2.0))
                time.sleep(pause_s)
        assert camera.frames_dropped == 0
    return frames


@pytest.mark.parametrize("compressed", [True, False])  # librealsense's lossless compression, or the images as they came
def test_playback_is_bit_identical_to_the_live_frames(small_geometry, scene, tmp_path, compressed):
    path = tmp_path / "run.db3"
    live = record(small_geometry, scene, path, 8, compressed=compressed)
    played = play(path)
    assert_same_frames(played, live)
    assert [f.index for f in played] == list(range(8))
    assert ("compressed" in _topics(path)) == compressed


def _topics(path) -> str:
    """The recording's topic names (a SQLite file of ROS 2's rosbag2)."""
    import sqlite3

    with sqlite3.connect(path) as db:
        return " ".join(name for (name,) in db.execute("SELECT name FROM topics"))


def test_playback_with_processing_equals_live_processing(small_geometry, scene, tmp_path):
    path = tmp_path / "run.db3"
    live = record(small_geometry, scene, path, 4, processing="librealsense")
    played = play(path, processing="librealsense")
    assert all(f.depth_aligned for f in played)
    assert_same_frames(played, live)


def test_a_slow_consumer_still_gets_every_frame(small_geometry, scene, tmp_path):
    # recorded at 30 fps; played in real time, a consumer taking 60 ms a frame would lose half
    path = tmp_path / "run.db3"
    live = record(small_geometry, scene, path, 6)
    assert_same_frames(play(path, pause_s=0.06), live)


def test_geometry_and_colour_format_are_read_from_the_recording(small_geometry, scene, tmp_path):
    path = tmp_path / "run.db3"
    record(small_geometry, scene, path, 1)
    camera = RecordingCamera(path)
    for unknown in ("color_intrinsics", "delivers_yuyv"):
        with pytest.raises(CameraError, match="known once the camera has started"):
            getattr(camera, unknown)
    camera.probe()  # what `cell run` does before it opens the log, which is set up for the colour it will hold
    assert camera.delivers_yuyv is True
    with camera:
        assert_frame_geometry(camera, small_geometry, RECORDED_EXTRINSICS_ATOL)
        assert "run.db3" in camera.description and "synthetic" in camera.description


def test_a_missing_recording_is_named(tmp_path):
    path = tmp_path / "nowhere.db3"
    with pytest.raises(RecordingError, match="nowhere.db3: no such recording") as error:
        RecordingCamera(path).start()
    assert error.value.path == str(path)


@pytest.mark.parametrize("name, content", [
    ("notes.db3", b"this is not a database\n"),
    ("notes.bag", b"this is not a rosbag\n"),
    ("empty.db3", b""),
])
def test_a_file_that_is_not_a_recording_is_named(tmp_path, name, content):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(RecordingError, match=f"{name}: not a playable RealSense recording"):
        RecordingCamera(path).start()


def test_a_truncated_recording_is_named(small_geometry, scene, tmp_path):
    path = tmp_path / "run.db3"
    record(small_geometry, scene, path, 3)
    cut = tmp_path / "cut.db3"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size // 3])
    with pytest.raises(RecordingError, match="cut.db3: not a playable RealSense recording"):
        RecordingCamera(cut).start()


def test_only_recording_suffixes_are_accepted(tmp_path):
    with pytest.raises(RecordingError, match=r"run.mp4: a recording ends in .bag or .db3"):
        RecordingCamera(tmp_path / "run.mp4")


def test_a_frame_late_on_a_busy_machine_is_waited_for_not_taken_for_a_lost_camera(small_geometry, scene, tmp_path):
    """A live camera's frame timeout does not apply to a recording: reading a frame takes longer than 0.1 ms,
    and every frame still comes, then the end."""
    path = tmp_path / "run.db3"
    live = record(small_geometry, scene, path, 6)
    played = []
    with RecordingCamera(path) as camera:
        with pytest.raises(RecordingEnded, match="end of recording after"):
            while True:
                played.append(camera.next_frame(timeout_s=1e-4))
    assert_same_frames(played, live)


def test_a_recording_of_rgb8_colour_plays_back_as_bgr_without_yuyv(small_geometry, scene, tmp_path):
    # what a camera asked for rgb8 records (librealsense's conversion of the imager's YUYV): BGR frames only, and
    # the camera says so before the first frame, for the log to hold a PNG of them
    path = tmp_path / "rgb8.db3"
    device = SoftwareRgbd(small_geometry, FPS, "REC-RGB8", record_to=path, color_format=rs.format.rgb8)
    for number in range(4):
        color_bgr, depth_z16 = scene.images(number)
        device.inject(number, number * 1000.0 / FPS, cv2.cvtColor(color_bgr, cv2.COLOR_BGR2RGB), depth_z16)
        assert device.collect(number, timeout_s=2.0) is not None
    device.close()
    camera = RecordingCamera(path)
    camera.probe()
    assert camera.delivers_yuyv is False
    played = play(path)
    assert [f.index for f in played] == list(range(4))
    depths = [scene.images(number)[1] for number in range(4)]
    for number, frame in enumerate(played):
        assert frame.color_yuyv is None
        np.testing.assert_array_equal(frame.color_bgr, scene.images(number)[0])  # the rgb8 bytes, as BGR, exactly
        np.testing.assert_array_equal(frame.depth_z16, depths[number])  # paired by timestamp



def test_depth_frames_recorded_before_the_first_colour_frame_are_all_played(small_geometry, scene, tmp_path):
    """A device's streams arrive on their own: here depth frames 0 to 2 reach the recording before colour
    frame 0. rs.pipeline's syncer would send them on without colour and drop them; every pair is played."""
    path = tmp_path / "depth_first.db3"
    device = SoftwareRgbd(small_geometry, FPS, "REC-DEPTH-FIRST", record_to=path)
    images = [scene.images(number) for number in range(6)]
    order = [("depth", n) for n in range(3)] + [("color", n) for n in range(3)]
    order += [(stream, n) for n in range(3, 6) for stream in ("depth", "color")]
    for stream, number in order:
        t_ms = number * 1000.0 / FPS
        if stream == "depth":
            device.inject_depth(number, t_ms, images[number][1])
        else:
            device.inject_color(number, t_ms, bgr_to_yuyv(images[number][0]))
        time.sleep(0.01)  # recorded in this order
    device.close()
    played = play(path)
    assert [f.index for f in played] == list(range(6))
    for number, frame in enumerate(played):
        assert frame.timestamp_ms == pytest.approx(number * 1000.0 / FPS, abs=1e-3)
        np.testing.assert_array_equal(frame.depth_z16, images[number][1])
        np.testing.assert_array_equal(frame.color_yuyv, bgr_to_yuyv(images[number][0]))


def _without(path, stream_topic: str, keep_stream: bool = False) -> None:
    """Delete a stream from a recording (a SQLite file): its frames, and unless `keep_stream` its
    description too (a session recorded without it)."""
    import sqlite3

    frames = f"%/{stream_topic}/image/%"
    with sqlite3.connect(path) as db:
        pattern = frames if keep_stream else f"%/{stream_topic}/%"
        db.execute("DELETE FROM messages WHERE topic_id IN (SELECT id FROM topics WHERE name LIKE ?)", (pattern,))
        db.execute("DELETE FROM topics WHERE name LIKE ?", (pattern,))


@pytest.mark.parametrize("topic, name", [("Color_0", "colour"), ("Depth_0", "depth")])
def test_a_recording_without_a_stream_is_named(small_geometry, scene, tmp_path, topic, name):
    path = tmp_path / "run.db3"
    record(small_geometry, scene, path, 2)
    _without(path, topic)
    with pytest.raises(RecordingError, match=f"run.db3: not a playable .* depth and colour \\(no {name} stream\\)"):
        RecordingCamera(path).start()


def test_depth_frames_without_colour_frames_are_counted_as_dropped(small_geometry, scene, tmp_path):
    path = tmp_path / "run.db3"
    record(small_geometry, scene, path, 5)
    _without(path, "Color_0", keep_stream=True)  # the colour stream is described, its frames are gone
    with RecordingCamera(path) as camera:
        with pytest.raises(RecordingEnded, match="end of recording after 0 frames; 5 depth frames found no colour "
                                                 "frame within 16.7 ms of its timestamp"):
            camera.next_frame(timeout_s=2.0)
        assert camera.frames_dropped == 5


def test_a_recording_with_an_infrared_stream_plays_its_depth_and_colour(small_geometry, scene, tmp_path):
    """What a D435i's own recording holds (realsense-viewer's): the stereo module's infrared stream beside
    depth. Only depth and colour are played, each pair exactly, and the other stream costs no frame."""
    path = tmp_path / "with_infrared.db3"
    device = rs.software_device()
    device.register_info(rs.camera_info.name, "D435i with infrared")
    stereo, rgb = device.add_sensor("Stereo Module"), device.add_sensor("RGB Camera")
    depth = stereo.add_video_stream(video_stream(rs.stream.depth, rs.format.z16, 2, 0, small_geometry.depth_intrinsics,
                                                 FPS))
    infrared = stereo.add_video_stream(video_stream(rs.stream.infrared, rs.format.y8, 1, 2,
                                                    small_geometry.depth_intrinsics, FPS))
    color = rgb.add_video_stream(video_stream(rs.stream.color, rs.format.yuyv, 2, 1, small_geometry.color_intrinsics,
                                              FPS))
    stereo.add_read_only_option(rs.option.depth_units, float(small_geometry.depth_scale_m))
    depth.register_extrinsics_to(color, extrinsics_to_rs(small_geometry.depth_to_color))
    recorder = rs.recorder(str(path), device, False)
    sensors, sink = list(recorder.query_sensors()), rs.frame_queue(64)
    for sensor in sensors:
        sensor.open(sensor.get_stream_profiles())
        sensor.start(sink)
    images = [scene.images(number) for number in range(5)]
    for number, (color_bgr, depth_z16) in enumerate(images):
        t_ms = number * 1000.0 / FPS
        stereo.on_video_frame(software_frame(depth, number, t_ms, depth_z16, float(small_geometry.depth_scale_m)))
        stereo.on_video_frame(software_frame(infrared, number, t_ms, (depth_z16 % 256).astype(np.uint8)))
        rgb.on_video_frame(software_frame(color, number, t_ms, bgr_to_yuyv(color_bgr)))
        time.sleep(0.01)
    for sensor in sensors:
        sensor.stop()
        sensor.close()
    del recorder, sensors  # the recorder writes the end of its file when the last reference goes
    assert "Infrared" in _topics(path)
    played = play(path)
    assert [f.index for f in played] == list(range(5))
    for frame, (color_bgr, depth_z16) in zip(played, images):
        np.testing.assert_array_equal(frame.depth_z16, depth_z16)
        np.testing.assert_array_equal(frame.color_yuyv, bgr_to_yuyv(color_bgr))
