"""Build the parts one job runs on — the real cell or the simulated one.

`--robot sim` starts the robot simulator on loopback (real TCP): in a process
of its own, as a controller is another machine, so that it never competes with
the tracking loop for the interpreter lock; with `--camera sim` in the cell's
process instead, since the synthetic scene renders the simulator's true clamp
poses on every frame. `--camera sim` renders the synthetic cell through
pyrealsense2's software device. The synthetic scene follows the simulator's
true clamp poses, or, with an external robot (`--robot HOST:PORT`), the grip
points that robot reports (orientations from the job's path at the nearest
path progress).
"""

from __future__ import annotations

from contextlib import ExitStack
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from cell.calibration.policy import calibrate_from_camera, calibration_path
from cell.camera import Faults as CameraFaults
from cell.camera import CameraGeometry, open_camera
from cell.rapid.client import RobotClient, parse_address
from cell.rapid.errors import RobotLinkError
from cell.rapid.sim_process import SimulatorProcess
from cell.rapid.simulator import Faults as RobotFaults
from cell.rapid.simulator import RobotSimulator
from cell.rapid.trajectory import Trajectory
from cell.supervisor import CellParts
from cell.values import GripperReply


class BadSetup(ValueError):
    """An option names something that cannot be used (an address, a file)."""

    component = "setup"  # what the operator's fault sentence names


@dataclass(frozen=True)
class RunOptions:
    robot: str = "sim"
    camera: str = "sim"
    log_dir: str = "logs"
    calibration_file: str | None = None
    recalibrate: bool = False
    reference_log: str | None = None
    log_format: int = 2
    #: the synthetic camera paces frames to its fps (False: as fast as consumed)
    realtime: bool = True
    robot_faults: RobotFaults = field(default_factory=RobotFaults)
    camera_faults: CameraFaults = field(default_factory=CameraFaults)


class ReportedPoses:
    """Clamp poses that follow an external robot's replies (for `--camera sim`)."""

    def __init__(self, job):
        self.trajectory = Trajectory(job)
        self._progress_s = 0.0
        right, left = self.trajectory.grip_points_base_m(0.0)
        self._points = (np.asarray(right), np.asarray(left))

    def update(self, reply: GripperReply) -> None:
        self._progress_s = self.trajectory.progress_of(reply.right_base_m, reply.left_base_m,
                                                       not_before_s=self._progress_s)
        self._points = (np.asarray(reply.right_base_m), np.asarray(reply.left_base_m))

    def clamp_poses_base(self) -> tuple[np.ndarray, np.ndarray]:
        poses = []
        for tcp, point in zip(self.trajectory.tcp_poses_base(self._progress_s), self._points):
            pose = tcp.copy()
            pose[:3, 3] = point
            poses.append(pose)
        return poses[0], poses[1]


class SimulatedScene:
    """The synthetic cell as the camera's render callable, keeping each frame's truth."""

    def __init__(self, job, clamp_poses_base):
        from cell.sim import SimScene

        self.scene = SimScene(job)
        p = self.scene.profile
        self.geometry = CameraGeometry(p.color_intrinsics, p.depth_intrinsics, p.depth_to_color, p.depth_scale_m)
        self.fps = job.camera.fps
        self._clamp_poses_base = clamp_poses_base
        self._truth: dict[int, object] = {}

    def render(self, index: int, t_s: float):
        right, left = self._clamp_poses_base()
        frame = self.scene.render(t_s, right, left)
        self._truth[index] = frame.truth
        # frames the consumer skipped never ask for their truth; keep the map small
        for old in [k for k in self._truth if k < index - 4 * self.fps]:
            del self._truth[old]
        return frame.color_bgr, frame.depth_z16

    def truth_for(self, timestamp_ms: float):
        return self._truth.get(int(round(timestamp_ms * self.fps / 1000.0)))


def assemble(job, job_path: str | Path, job_text: str, options: RunOptions) -> CellParts:
    """Start what the job needs (the robot simulator) and return the parts, camera not started."""
    from cell.joblog import JobLogWriter
    from cell.tracker import Tracker
    from cell.tracker.compiled import ready as prepare_tracker

    params = job.tracker
    reference = _reference(options.reference_log, params) if options.reference_log else None
    with ExitStack() as started:  # undone if anything below fails; kept for the job's end otherwise
        scene = None
        if options.camera != "sim":  # first: a camera that cannot be used is reported before a simulator starts
            camera = open_camera(options.camera, job_camera=job.camera)
            if hasattr(camera, "probe"):
                camera.probe()  # a file that is no playable recording is bad input: before anything connects
        simulator, client, address, feed = _robot(job, options)
        if simulator is not None:
            started.callback(simulator.stop)
        on_reply = feed.update if isinstance(feed, ReportedPoses) else None
        if options.camera == "sim":
            scene = SimulatedScene(job, feed.clamp_poses_base)
            camera = open_camera("sim", job_camera=job.camera, render=scene.render, profile=scene.geometry,
                                 realtime=options.realtime, faults=options.camera_faults)
        # last: an option that names something unusable must not leave an empty log behind
        log = JobLogWriter(new_log_path(options.log_dir, job.name), job_path, job_text,
                           log_format=options.log_format, color_codec="yuyv" if camera.delivers_yuyv else "png")
        close = started.pop_all().close
    cal_path = calibration_path(job, job_path, options.calibration_file)

    def calibrate(cam):
        return calibrate_from_camera(cam, job, cal_path, recalibrate=options.recalibrate,
                                     note=log.write_event)

    def make_tracker(calibration):
        return Tracker(params, calibration, reference).track

    def frame_extras(frame):
        truth = scene.truth_for(frame.timestamp_ms)
        if truth is not None:
            log.write_truth(frame.index, truth.centreline_base_m, truth.centreline_cam_m)

    return CellParts(camera=camera, robot=client, robot_address=address, log=log, calibrate=calibrate,
                     make_tracker=make_tracker, prepare_tracker=prepare_tracker,
                     frame_extras=frame_extras if scene is not None else None, on_reply=on_reply, close=close)


def new_log_path(log_dir: str | Path, job_name: str) -> Path:
    """`LOG_DIR/JOB-YYYYmmddTHHMMSSZ.mcap`, with a counter if that name is taken."""
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    path = Path(log_dir) / f"{job_name}-{stamp}.mcap"
    n = 1
    while path.exists():
        path = Path(log_dir) / f"{job_name}-{stamp}-{n}.mcap"
        n += 1
    return path


def _robot(job, options: RunOptions):
    """(simulator or None, client, address text, clamp pose feed or None)."""
    robot = job.robot
    if options.robot == "sim" and options.camera != "sim":
        simulator, feed = SimulatorProcess(job, faults=options.robot_faults).start(), None
        host, port = simulator.address
    elif options.robot == "sim":
        simulator = RobotSimulator(job, host="127.0.0.1", port=0, faults=options.robot_faults).start()
        host, port = simulator.address
        feed = _SimulatorPoses(simulator)
    else:
        try:
            host, port = parse_address(options.robot, robot.port)
        except RobotLinkError as exc:
            raise BadSetup(f"--robot {options.robot!r}: {exc}") from None
        simulator, feed = None, ReportedPoses(job)
    client = RobotClient(host, port, connect_timeout_s=robot.connect_timeout_s,
                         reply_timeout_s=robot.reply_timeout_s, robot=robot,
                         dlo_axes_tool=job.grip_offsets.dlo_axes_tool())
    return simulator, client, f"{host}:{port}", feed


class _SimulatorPoses:
    def __init__(self, simulator: RobotSimulator):
        self.simulator = simulator

    def clamp_poses_base(self):
        return self.simulator.true_grip_poses_base()


def _reference(path: str, params):
    """Segmentation masks of an occlusion-free run of the job (thesis 4.6.1), streamed from its log."""
    from cell.joblog import LogReader, LogReadError, read_head
    from cell.tracker import TrackerError, reference_masks

    def pairs():
        frames = {}
        for entry in LogReader(path):
            if entry.kind == "frame":
                frames[entry.value.index] = entry.value
            elif entry.kind == "grippers" and entry.value[0] in frames:
                yield frames.pop(entry.value[0]), entry.value[1]

    try:
        calibration = read_head(path).calibration
        if calibration is None:
            raise BadSetup(f"--reference {path}: the log holds no calibration, so no tracked frames")
        # the masks are image-space crops; the reference run's own calibration places its gripper points
        return reference_masks(pairs(), params, calibration)
    except (LogReadError, TrackerError) as exc:
        raise BadSetup(f"--reference {path}: {exc}") from None

