"""A job's depth band takes in the DLO it holds: the rod model's shape at the end of the path
(the sinusoid_3d job's trough sags deepest), seen from the job's camera, lies within the band
wherever the fingers do not hide it (2 cm of arc from each grip point)."""

import numpy as np
import pytest
from sim_support import history, job_path

from cell.job import load_job
from cell.sim.geometry import look_at_pose

FINGERS_M = 0.02


@pytest.mark.parametrize("name", ["sinusoid_3d_dlo1", "quadratic_dlo8"])
def test_the_depth_band_holds_the_dlo_at_the_end_of_the_path(name):
    job = load_job(job_path(name))
    pose = job.camera.pose_base
    base_to_cam = np.linalg.inv(look_at_pose(pose.position_m, pose.look_at_m, pose.image_right_base))
    centre = history(job).centreline_base_m
    depth_m = (centre @ base_to_cam[:3, :3].T + base_to_cam[:3, 3])[:, 2]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centre, axis=0), axis=1))])
    seen = (arc > FINGERS_M) & (arc < arc[-1] - FINGERS_M)
    near, far = job.tracker.depth_band_m
    radius = job.dlo_spec.diameter_m / 2.0
    # the camera sees the near side of the tube: from the axis minus a radius to the axis
    assert near <= (depth_m[seen] - radius).min() and depth_m[seen].max() <= far, (depth_m.min(), depth_m.max())
