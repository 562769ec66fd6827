"""`cell run --live` and `cell replay --live` watched by a real Foxglove WebSocket viewer.

Everything is real: the simulated cell (robot simulator on loopback TCP, the synthetic D435i
through pyrealsense2), the Foxglove SDK's server, a viewer speaking the protocol over a
socket (tests/live/viewer.py) and decoding with the schemas the server advertised. What the
viewer received is compared with the job's log, which the viewer never reads.
"""

from __future__ import annotations

import re
import socket
import threading
from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from cell.cli import _parser
from cell.commands.run import run_main
from cell.joblog import LogReader, read_log
from live_job import MAIN_JOB, LiveProcess
from viewer import Received, Viewer

LOG_CHANNELS = {"/camera/color": "foxglove.RawImage", "/camera/depth": "foxglove.RawImage",
                "/tf": "foxglove.FrameTransform", "/cell/shape_line": "foxglove.SceneUpdate",
                "/cell/events": "foxglove.Log"}
LIVE_CHANNELS = {"/live/mask": "foxglove.RawImage", "/live/cloud": "foxglove.PointCloud",
                 "/live/tube": "foxglove.SceneUpdate", "/live/grippers": "foxglove.SceneUpdate",
                 "/live/state": "foxglove.Log"}
TRACKED_RGB = (0.1, 0.8, 0.2)


def _logged_colors(log) -> dict[bytes, int]:
    """The YUYV bytes of each /camera/color record of the log, and its log time (read as Foxglove reads it)."""
    with open(log, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return {m.data: message.log_time for _, _, message, m in reader.iter_decoded_messages(topics=["/camera/color"])}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Job:
    """`cell run` of the main job on the simulated cell, in this process, camera as fast as consumed
    (every frame is delivered and tracked: a frame the loop did not take is a dropped frame)."""

    def __init__(self, tmp, calibration, duration_s: float):
        self.port = _free_port()
        self.log_dir = tmp / "logs"
        args = _parser().parse_args(["run", str(MAIN_JOB), "--no-dashboard", "--duration", str(duration_s),
                                     "--log-dir", str(self.log_dir), "--calibration", str(calibration),
                                     "--live", f"127.0.0.1:{self.port}"])
        self.code = None
        self.thread = threading.Thread(target=self._run, args=(args,), daemon=True)
        self.thread.start()

    def _run(self, args) -> None:
        self.code = run_main(args, realtime=False)

    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def finish(self, timeout_s: float = 120):
        self.thread.join(timeout_s)
        assert not self.thread.is_alive(), "the job did not end"
        (log,) = self.log_dir.glob("*.mcap")
        return log


def _connect(url: str, **kwargs) -> Viewer:
    for _ in range(100):
        try:
            return Viewer(url, **kwargs)
        except OSError:
            threading.Event().wait(0.05)  # the job is still loading its modules
    raise AssertionError(f"no server at {url}")


def _by_topic(received: list[Received]) -> dict[str, list[Received]]:
    out = defaultdict(list)
    for item in received:
        out[item.topic].append(item)
    return out


def _line_points(update) -> np.ndarray:
    (entity,) = update.entities
    if not entity.lines:
        return np.zeros((0, 3))
    return np.array([[p.x, p.y, p.z] for p in entity.lines[0].points])


def _summary(contents) -> str:
    (line,) = [e.text for e in contents.events if e.text.startswith("live view on")]
    return line


def test_a_stalled_viewer_costs_the_job_nothing(tmp_path, calibration_file):
    # 4 s: even a loaded machine's 9 frames/s send more than the viewer's 128-message backlog holds
    job = Job(tmp_path, calibration_file, duration_s=4.0)
    # reads nothing more once subscribed, and never gives up on the server: only the job can end it
    stalled = _connect(job.url(), max_queue=1, keepalive=False)
    stalled.wait_for_topics(LOG_CHANNELS.keys() | LIVE_CHANNELS.keys())
    stalled.subscribe_all()
    log = job.finish()
    assert job.code == 0
    contents = read_log(log)
    # every frame the camera delivered was tracked: no frame skipped, each has its shape
    indices = [frame.index for frame in contents.frames]
    assert indices == list(range(indices[0], indices[0] + len(indices))) and len(indices) >= 10
    assert sorted(contents.shapes) == indices
    summary = _summary(contents)
    sent = int(re.search(r"(\d+) messages sent", summary).group(1))
    assert "0 dropped (live thread behind)" in summary
    got = stalled.drain(idle_s=2.0)
    stalled.close()
    print(f"stalled viewer: {len(got)} of {sent} messages; {summary}")
    # the SDK dropped what this viewer could not take, and said so (at most once every 30 s in a
    # process: this test comes first in the module so that no other viewer used that up)
    assert len(got) < sent
    assert "fell behind" in summary
    # the job ended without waiting for that viewer to take what the server was sending it
    assert "a viewer that stopped reading was left to close its connection" in summary


@pytest.fixture(scope="module")
def watched_job(tmp_path_factory, calibration_file):
    """A job watched from its start by a viewer subscribed to every channel, reading all the time."""
    tmp = tmp_path_factory.mktemp("watched")
    job = Job(tmp, calibration_file, duration_s=2.0)
    viewer = _connect(job.url())
    viewer.wait_for_topics(LOG_CHANNELS.keys() | LIVE_CHANNELS.keys())
    viewer.subscribe_all()
    received = viewer.drain(idle_s=15)
    log = job.finish()
    viewer.close()
    return job, viewer, _by_topic(received), log


def test_the_viewer_gets_every_channel_of_the_log_and_the_live_ones_from_a_read_only_server(watched_job):
    job, viewer, received, log = watched_job
    assert job.code == 0
    assert viewer.server_info["capabilities"] == []  # no publish, services, parameters, assets, graph
    advertised = {c["topic"]: c["schemaName"] for c in viewer.channels.values()}
    assert advertised == {**LOG_CHANNELS, **LIVE_CHANNELS}
    assert set(received) == set(advertised)


def test_images_arrive_whole_and_the_line_is_the_logged_shape(watched_job):
    _, _, received, log = watched_job
    contents = read_log(log)
    assert "0 dropped" in _summary(contents)
    colors = {frame.color_yuyv.tobytes(): frame for frame in contents.frames}
    depths = {frame.depth_z16.astype("<u2").tobytes() for frame in contents.frames}
    logged = _logged_colors(log)
    assert len(received["/camera/color"]) >= 5
    for item in received["/camera/color"]:
        image = item.message
        assert image.encoding == "yuyv" and image.data in logged  # the very bytes the log holds: the camera's
        frame = colors[image.data]  # a logged frame's pixels exactly
        assert (image.width, image.height, image.step) == (848, 480, 2 * 848)
        assert image.frame_id == "camera_color_optical_frame" and frame.index >= 0
    for item in received["/camera/depth"]:
        assert item.message.encoding == "16UC1" and item.message.data in depths
    for item in received["/live/mask"]:
        mask = np.frombuffer(item.message.data, np.uint8).reshape(item.message.height, item.message.width)
        assert item.message.encoding == "mono8" and mask.shape == (480, 848) and set(np.unique(mask)) <= {0, 255}
        assert np.count_nonzero(mask) > 100  # the cable's pixels
    assert len(received["/live/mask"]) == len(received["/camera/color"])

    # every frame's line, in order, each exactly the logged shape's points in the base frame
    shapes = [contents.shapes[i] for i in sorted(contents.shapes)]
    lines = received["/cell/shape_line"]
    assert len(lines) == len(shapes) >= 10
    for item, shape in zip(lines, shapes):
        points = _line_points(item.message)
        assert np.array_equal(points, shape.points_base_m)
        color = item.message.entities[0].lines[0].color
        assert shape.status != "tracked" or np.allclose((color.r, color.g, color.b), TRACKED_RGB)
    assert len(received["/live/cloud"]) == len(shapes) == len(received["/live/grippers"])
    replies = [contents.grippers[i] for i in sorted(contents.grippers)]
    for item, reply in zip(received["/live/grippers"], replies):
        spheres = [(s.pose.position.x, s.pose.position.y, s.pose.position.z) for s in item.message.entities[0].spheres]
        assert np.array_equal(spheres, [reply.right_base_m, reply.left_base_m])


def test_the_live_only_channels_hold_what_the_tracker_kept(watched_job):
    _, _, received, log = watched_job
    contents = read_log(log)
    clouds = received["/live/cloud"]
    for item in clouds:
        cloud = item.message
        xyz = np.frombuffer(cloud.data, np.float32).reshape(-1, 3)
        assert cloud.point_stride == 12 and [f.name for f in cloud.fields] == ["x", "y", "z"]
        assert cloud.frame_id == "camera_color_optical_frame"
        assert len(xyz) >= 10 and (0.2 < xyz[:, 2]).all() and (xyz[:, 2] < 2.0).all()  # metres in front
    # the cloud is what the curve was fitted to: the fitted centreline runs through it
    shapes = [contents.shapes[i] for i in sorted(contents.shapes)]
    xyz = np.frombuffer(clouds[-1].message.data, np.float32).reshape(-1, 3)
    nearest = np.linalg.norm(xyz[:, None, :] - shapes[-1].points_cam_m[None, :, :], axis=2).min(axis=1)
    assert np.median(nearest) < 0.01
    tubes = [t.message.entities[0] for t in received["/live/tube"]]
    drawn = [t for t in tubes if t.lines]
    assert drawn, "the tube gate runs once a shape is tracked"
    assert drawn[-1].lines[0].thickness > 0 and len(drawn[-1].lines[0].points) >= 2
    camera = [i.message for i in received["/tf"] if i.message.parent_frame_id == "base"][-1]
    assert camera.child_frame_id == "camera_color_optical_frame"
    assert np.allclose([camera.translation.x, camera.translation.y, camera.translation.z],
                       contents.calibration.cam_to_base[:3, 3])
    states = [i.message.message for i in received["/live/state"]]
    assert any(s.startswith("tracking") for s in states)


def test_replay_plays_the_log_to_a_viewer_with_its_recorded_times(watched_job):
    _, _, _, log = watched_job
    shape_times, frame_times = [], {}
    for entry in LogReader(log):
        if entry.kind == "shape":
            shape_times.append((entry.log_time_ns, entry.value))
        elif entry.kind == "frame":
            frame_times[entry.value.color_yuyv.tobytes()] = entry.log_time_ns
    process = LiveProcess("replay", str(log), "--no-progress", "--live", "0")
    try:
        viewer = _connect(process.url)
        viewer.wait_for_topics(LOG_CHANNELS.keys() | LIVE_CHANNELS.keys())
        viewer.subscribe_all()
        received = _by_topic(viewer.drain(idle_s=15))
        assert process.wait() == 0, process.err
    finally:
        process.kill()
    assert "identical" in process.out
    lines = received["/cell/shape_line"]
    assert [item.log_time_ns for item in lines] == [t for t, _ in shape_times]
    for item, (_, shape) in zip(lines, shape_times):
        assert np.array_equal(_line_points(item.message), shape.points_base_m)
    assert received["/camera/color"]
    logged = _logged_colors(log)  # the replay sends the colour the log holds: the same bytes, at the same times
    for item in received["/camera/color"]:
        assert item.log_time_ns == frame_times[item.message.data] == logged[item.message.data]
    assert len(received["/live/cloud"]) == len(shape_times)  # the replay tracked every frame again
