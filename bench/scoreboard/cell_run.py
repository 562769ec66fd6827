"""One job on the simulated cell, frame by frame, deterministically and without TCP.

What `cell run --robot sim --camera sim` does per frame, minus the sockets and the
wall clock: the robot simulator's trajectory gives the arms' pose at path time t;
the synthetic cell renders the DLO clamped at the *true* grip poses (with the
robot's residual error); the frame goes through the camera layer (pyrealsense2's
software device, as `SyntheticCamera` delivers it); the gripper reply carries the
*reported* grip points (CRobT + offsets), rounded to the protocol's micrometres.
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
from cell.rapid.protocol import Phase, m_to_um, um_to_m
from cell.rapid.simulator import RobotSimulator
from cell.rapid.trajectory import Trajectory
from cell.rotations import rotation_from_vector
from cell.sim import SimScene
from cell.values import Calibration, Frame, GripperReply

#: frames rendered at the start pose to calibrate the camera (its ArUco marker), as `cell run` does
CALIBRATION_FRAMES = 3


def run_length_s(job: Job) -> float:
    """Path time from START to the end of the hold (s)."""
    return Trajectory(job).duration_s + job.motion.hold_s


#: how far the DLO's direction where a gripper holds it may lie from the gripper's own axis
#: (a cable seated a little askew in the fingers), fixed for each gripper in a run
GRASP_ERROR_DEG = 3.0


@dataclass(frozen=True)
class CellFrame:
    t_s: float  # path time
    frame: Frame
    reply: GripperReply
    truth_base_m: np.ndarray  # (N, 3) the true centreline between the grippers, base frame
    #: the DLO's direction at the right and the left grip point from the grippers' reported
    #: orientation (unit vectors, base frame, right to left): what a reply with orientation would add
    tangents_base: tuple[np.ndarray, np.ndarray] = (None, None)

    def reply_with_tangents(self) -> GripperReply:
        return dataclasses.replace(self.reply, right_tangent_base=self.tangents_base[0],
                                   left_tangent_base=self.tangents_base[1])


class CellRun:
    """The frames of one job (a scenario's variant) at fixed path times.

    `robot_seed` defaults to the job's scene seed; a reference run of the same robot
    keeps the robot's seed and changes the scene's (other sensor noise, same robot).
    `index_offset` shifts the frame indices that seed the renderer's noise.
    """

    def __init__(self, job: Job, frames: int, robot_seed: int | None = None, index_offset: int = 0):
        self.job = job
        self.robot = RobotSimulator(job, seed=robot_seed)  # never started: its trajectory and error only
        self.run_s = run_length_s(job)
        self.times_s = np.linspace(0.0, self.run_s, frames)
        self.index_offset = index_offset
        # each gripper's grasp error: the DLO's direction in the tool frame, the tool's x axis turned
        # by GRASP_ERROR_DEG about an axis across it, in a direction of its own
        rng = np.random.default_rng((job.scene.seed if robot_seed is None else robot_seed) + 7)
        self._grasp_tool = [rotation_from_vector(np.radians(GRASP_ERROR_DEG) * np.array([0.0, np.cos(a), np.sin(a)]))
                            @ np.array([1.0, 0.0, 0.0]) for a in rng.uniform(0.0, 2.0 * np.pi, 2)]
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
        """The GRIPPERS reply at path time t: reported grip points, to the micrometre."""
        right, left = self.robot.reported_grip_points_base_m(t_s)
        on_wire = [np.array([um_to_m(m_to_um(v)) for v in p]) for p in (right, left)]
        phase = Phase.MOVING if t_s < self.robot.trajectory.duration_s else Phase.FINISHED
        return GripperReply(on_wire[0], on_wire[1], int(phase), 0, 0.0, t_s)

    def tangents(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """The DLO's direction at each grip point at path time t, from the orientation the robot
        reports (its TCP's, without its residual error): the grip frame's x axis lies along the
        DLO (cell/sim/poses.py), turned by each gripper's grasp error (GRASP_ERROR_DEG)."""
        tcp = self.robot.trajectory.tcp_poses_base(t_s)
        return tcp[0][:3, :3] @ self._grasp_tool[0], tcp[1][:3, :3] @ self._grasp_tool[1]

    def frames(self) -> Iterator[CellFrame]:
        self.scene.reset()
        truths: dict[int, np.ndarray] = {}
        fps = self.job.camera.fps
        camera = self._camera(self.times_s, [self.index_offset + round(t * fps) for t in self.times_s], truths)
        try:
            for k, t in enumerate(self.times_s):
                frame = camera.next_frame()
                yield CellFrame(float(t), frame, self.reply(float(t)), truths.pop(k), self.tangents(float(t)))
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
