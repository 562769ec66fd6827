"""One job on the simulated cell, frame by frame, deterministically and without TCP.

What `cell run --robot sim --camera sim` does per frame, minus the sockets and the
wall clock: the robot simulator's trajectory gives the arms' pose at path time t;
the synthetic cell renders the DLO clamped at the *true* grip poses (with the
robot's residual error); the frame goes through the camera layer (pyrealsense2's
software device, as `SyntheticCamera` delivers it); the gripper reply carries the
*reported* grip points (CRobT + offsets), rounded to the protocol's micrometres, and the
DLO's direction at each grip from the reported orientation (ORIENTATIONS), as the
RAPID link's client gives them.
Frames are taken at `frames` evenly spaced times from the start of the path to the
end of the hold; the DLO's rod model is solved at every camera frame in between
(`SimScene.advance`), so that it follows the motion as it does in a live run. The renderer's noise is seeded by (scene seed, frame index), the
robot's residual error by the robot seed: two runs give the same bytes.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Iterator

import numpy as np

from cell.calibration.calibrate import calibrate
from cell.camera import CameraGeometry, SyntheticCamera
from cell.job import Job
from cell.rapid.protocol import Phase, fields_to_quaternion, m_to_um, quaternion_to_fields, um_to_m
from cell.rapid.simulator import RobotSimulator
from cell.rapid.trajectory import Trajectory
from cell.rotations import matrix_from_wxyz, rotation_from_vector
from cell.sim import SimScene
from cell.values import Calibration, Frame, GripperReply

#: frames rendered at the start pose to calibrate the camera (its ArUco marker), as `cell run` does
CALIBRATION_FRAMES = 3


def run_length_s(job: Job) -> float:
    """Path time from START to the end of the hold (s)."""
    return Trajectory(job).duration_s + job.motion.hold_s


def frames_at(rate_hz: float, run_s: float) -> int:
    """How many frames, evenly spaced from the start to the end of a run of `run_s`, come at
    least `rate_hz` apart (both ends included)."""
    return int(np.ceil(run_s * rate_hz - 1e-9)) + 1


#: how far the DLO's direction where a gripper holds it may lie from the gripper's own axis
#: (a cable seated a little askew in the fingers), fixed for each gripper in a run
GRASP_ERROR_DEG = 3.0


@dataclass(frozen=True)
class CellFrame:
    t_s: float  # path time
    frame: Frame
    reply: GripperReply
    truth_base_m: np.ndarray  # (N, 3) the true centreline between the grippers, base frame

    def reply_positions_only(self) -> GripperReply:
        """The reply without the DLO's directions: what a protocol version 1 controller gives."""
        return dataclasses.replace(self.reply, right_tangent_base=None, left_tangent_base=None)


def _across(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """A unit vector across `axis`, at `angle_rad` about it from a fixed reference (for the x axis:
    cos y + sin z)."""
    reference = np.eye(3)[2 - int(np.argmin(np.abs(axis)[::-1]))]  # the base axis farthest from it, z first
    first = np.cross(reference, axis)
    first /= np.linalg.norm(first)
    return np.cos(angle_rad) * first + np.sin(angle_rad) * np.cross(axis, first)


class CellRun:
    """The frames of one job (a scenario's variant) at fixed path times.

    `robot_seed` defaults to the job's scene seed; a reference run of the same robot
    keeps the robot's seed and changes the scene's (other sensor noise, same robot).
    `index_offset` shifts the frame indices that seed the renderer's noise. `times_s`: the
    frames' path times (those of a live run, say) instead of `frames` evenly over the run.
    """

    def __init__(self, job: Job, frames: int, robot_seed: int | None = None, index_offset: int = 0,
                 times_s: np.ndarray | None = None):
        self.job = job
        self.robot = RobotSimulator(job, seed=robot_seed)  # never started: its trajectory and error only
        self.run_s = run_length_s(job)
        self.times_s = np.linspace(0.0, self.run_s, frames) if times_s is None else np.asarray(times_s, float)
        self.index_offset = index_offset
        # each gripper's grasp error: the DLO's direction in the tool frame, the job's axis turned
        # by GRASP_ERROR_DEG about an axis across it, in a direction of its own
        rng = np.random.default_rng((job.scene.seed if robot_seed is None else robot_seed) + 7)
        axes = job.grip_offsets.dlo_axes_tool()
        self._grasp_tool = None if axes is None else [
            rotation_from_vector(np.radians(GRASP_ERROR_DEG) * _across(axis, a)) @ axis
            for axis, a in zip(axes, rng.uniform(0.0, 2.0 * np.pi, 2))]
        self.scene = SimScene(job)
        p = self.scene.profile
        self.geometry = CameraGeometry(p.color_intrinsics, p.depth_intrinsics, p.depth_to_color, p.depth_scale_m)

    def _camera(self, times_s, indices, truths: dict) -> SyntheticCamera:
        fps = self.job.camera.fps
        solved = {"t": 0.0}

        def render(number: int, _t_s: float):
            t = float(times_s[number])
            # the camera's frames in between: the rod follows the motion as it does at the frame rate
            for between in np.arange(solved["t"] + 1.0 / fps, t - 0.5 / fps, 1.0 / fps):
                self.scene.advance(*self.robot.true_grip_poses_base(float(between)))
            solved["t"] = t
            right, left = self.robot.true_grip_poses_base(t)
            drawn = self.scene.render(t, right, left, index=int(indices[number]))
            truths[number] = drawn.truth.centreline_base_m
            return drawn.color_bgr, drawn.depth_z16

        camera = SyntheticCamera.from_geometry(self.geometry, self.job.camera.fps, render, realtime=False)
        camera.start()
        return camera

    def reply(self, t_s: float) -> GripperReply:
        """The reply at path time t: reported grip points, to the micrometre, and the DLO's direction
        at each grip from the orientation the robot reports (its TCP's, without its residual error,
        to the millionth) and the job's DLO axis in the tool frame, turned by each gripper's grasp
        error (GRASP_ERROR_DEG); no directions where the job's grip does not fix them."""
        right, left = self.robot.reported_grip_points_base_m(t_s)
        on_wire = [np.array([um_to_m(m_to_um(v)) for v in p]) for p in (right, left)]
        phase = Phase.MOVING if t_s < self.robot.trajectory.duration_s else Phase.FINISHED
        tangents = [None, None]
        if self._grasp_tool is not None:
            tangents = [matrix_from_wxyz(fields_to_quaternion(quaternion_to_fields(q_wxyz))) @ axis
                        for q_wxyz, axis in zip(self.robot.trajectory.tcp_orientations(t_s), self._grasp_tool)]
        return GripperReply(on_wire[0], on_wire[1], int(phase), 0, 0.0, t_s, tangents[0], tangents[1])

    def frames(self) -> Iterator[CellFrame]:
        self.scene.reset()
        truths: dict[int, np.ndarray] = {}
        fps = self.job.camera.fps
        camera = self._camera(self.times_s, [self.index_offset + round(t * fps) for t in self.times_s], truths)
        try:
            for k, t in enumerate(self.times_s):
                frame = camera.next_frame()
                yield CellFrame(float(t), frame, self.reply(float(t)), truths.pop(k))
        finally:
            camera.stop()

    def calibration(self) -> Calibration:
        """The ArUco calibration from frames at the start pose (the marker lies on the table)."""
        self.scene.reset()
        # distinct indices beyond the run's: the same pose, independent sensor noise
        indices = [self.index_offset + round(self.run_s * self.job.camera.fps) + 1 + k for k in range(CALIBRATION_FRAMES)]
        camera = self._camera(np.zeros(CALIBRATION_FRAMES), indices, {})
        try:
            images = [camera.next_frame().color_bgr for _ in range(CALIBRATION_FRAMES)]
            intrinsics = camera.geometry.color_intrinsics
        finally:
            camera.stop()
        settings = self.job.calibration
        return calibrate(images, intrinsics, settings.marker, max_reprojection_px=settings.max_reprojection_px,
                         min_frames=CALIBRATION_FRAMES)
