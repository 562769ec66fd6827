"""The methods on the scoreboard, each a frame-by-frame tracker of one run.

- `thesis`: the thesis's pipeline as it stands (fit along the camera's x axis, fixed
  depth band, the visible surface, no gate, outlier ratio 0.1);
- `+outliers`, `+axis`, `+band`, `+gate`: the project tracker (fit along the grippers)
  with one of the improvements beyond the thesis on (outlier_std_ratio 2.0, centreline,
  depth_band, gate);
- `default`: the project tracker with the job's own parameters and the replies as `cell run`
  gets them: grip points and the DLO's direction at each grip (ORIENTATIONS; the reported TCP
  orientation with a 3 degree grasp error, bench/scoreboard/cell_run.py);
- `curve`, `polynomial`: the default with the curve shape model (cell.tracker.curve) or the
  polynomials (the jobs whose shapes no polynomial follows choose the curve);
- `-outliers`, `-axis`, `-gate`, `-blobs`, `-farther`, `-stiffness`: the default with one improvement
  taken out (`-farther`: depth holes filled from the left, librealsense's mode 0, where the curve
  model's default takes a run's farther end, cell.tracker.holes; `-stiffness`: the chain bending
  alike for every DLO, as for the Ethernet cable, not stiffer for the stiffer hoses); `default+band`: the default with the
  adaptive depth band added (it did not earn its place in the default);
- `positions-only`: the default with grip points only, no directions: what `cell run` gets from a
  protocol version 1 controller, or for a job whose grip does not fix the DLO's direction;
- `cpd`: the peer (bench/peers/cpd.py) on the default tracker's cloud without its
  stateful filters (band and gate: CPD brings its own temporal prior), its nodes started
  from the curve model's first shape (a spanning tree through the cloud, as TrackDLO and
  CDCPD start; the polynomial's first shape would start it wrong on a loop or a U).
Each gets the reference run's masks in the scenarios that have one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from cell.job import Job
from cell.tracker import PRESETS, Tracker, TrackerParams, reference_masks
from cell.tracker.curve import BENDING_REFERENCE_M
from cell.values import Calibration

#: the project tracker before the improvements: the grippers' fitting frame, the rest the thesis's
PLAIN = dict(PRESETS["thesis"], fit_frame="grippers", depth_band="fixed")
THESIS = dict(PRESETS["thesis"], depth_band="fixed")


@dataclass(frozen=True)
class Result:
    status: str
    points_base_m: np.ndarray
    amse_xy_cm2: float
    amse_xz_cm2: float
    latency_ms: float


@dataclass(frozen=True)
class Method:
    name: str
    what: str
    params: Callable[[Job], TrackerParams]  # the tracker's (for the peer: its cloud's)
    peer: bool = False
    #: the replies without the DLO's direction at the grip points (a protocol version 1 controller)
    positions_only: bool = False


def _job_params(**changes) -> Callable[[Job], TrackerParams]:
    return lambda job: job.tracker.replace(**changes)


METHODS = (
    Method("thesis", "the thesis (camera x axis, fixed band, surface, no gate, outlier ratio 0.1)",
           _job_params(**THESIS)),
    Method("+outliers", "grippers frame + outlier ratio 2.0", _job_params(**{**PLAIN, "outlier_std_ratio": 2.0})),
    Method("+axis", "grippers frame + the surface moved to the axis", _job_params(**{**PLAIN, "centreline": "axis"})),
    Method("+band", "grippers frame + the adaptive depth band", _job_params(**{**PLAIN, "depth_band": "adaptive"})),
    Method("+gate", "grippers frame + the tube gate", _job_params(**{**PLAIN, "gate": "tube"})),
    Method("default", "the job's own tracker parameters (cell run): outliers, axis, gate, blobs, holes filled from "
           "their farther end", _job_params()),
    Method("curve", "default with the curve shape model: any smooth curve between the grip points",
           _job_params(shape_model="curve")),
    Method("polynomial", "default with the polynomials y(x), z(x) along the grippers (the thesis's shape model)",
           _job_params(shape_model="polynomial")),
    # leave one out: what each improvement adds to the others
    Method("-outliers", "default, outlier ratio back to 0.1", _job_params(outlier_std_ratio=PLAIN["outlier_std_ratio"])),
    Method("-axis", "default, fitting the surface", _job_params(centreline=PLAIN["centreline"])),
    Method("-gate", "default, no tube gate", _job_params(gate=PLAIN["gate"])),
    Method("-blobs", "default, keeping what of the DLO's colour is wider than the DLO", _job_params(blobs=PLAIN["blobs"])),
    Method("-farther", "default, a run of depth holes filled from its left end (librealsense's mode 0) rather than "
           "its farther end", _job_params(hole_filling="left")),
    Method("-stiffness", "default, every DLO's chain bending like the Ethernet cable's (curve_bending alone, not "
           "scaled by the DLO's bending length)", _job_params(dlo_bending_length_m=BENDING_REFERENCE_M)),
    Method("default+band", "default and the adaptive depth band (not the default: see docs/results.md)",
           _job_params(depth_band="adaptive")),
    Method("positions-only", "default, the replies without the DLO's direction at each grip point (a protocol "
           "version 1 controller, or a grip that does not fix it)", _job_params(), positions_only=True),
    Method("cpd", "CPD (pycpd) on the default tracker's cloud, band fixed, no gate, started from the curve model",
           _job_params(depth_band="fixed", gate="none", shape_model="curve"), peer=True),
)
BY_NAME = {m.name: m for m in METHODS}


class Runner:
    """One method on one run: `step(cell_frame) -> Result`, frames in order."""

    def __init__(self, method: Method, job: Job, calibration: Calibration, reference_frames=None):
        params = method.params(job)
        reference = None
        if reference_frames is not None:
            reference = reference_masks([(f.frame, f.reply) for f in reference_frames], params, calibration)
        if method.peer:
            from bench.peers.cpd import CpdTracker  # pycpd: the bench extra

            self._peer = CpdTracker(params, calibration, reference)
            self._tracker = None
        else:
            self._peer = None
            self._tracker = Tracker(params, calibration, reference)
        self._positions_only = method.positions_only

    def step(self, cell_frame) -> Result:
        if self._peer is not None:
            shape = self._peer.track(cell_frame.frame, cell_frame.reply)
            return Result(shape.status, shape.points_base_m, float("nan"), float("nan"), shape.latency_ms)
        start = time.perf_counter()
        reply = cell_frame.reply_positions_only() if self._positions_only else cell_frame.reply
        shape = self._tracker.track(cell_frame.frame, reply)
        latency = (time.perf_counter() - start) * 1e3
        return Result(shape.status, shape.points_base_m, shape.amse_xy_cm2, shape.amse_xz_cm2, latency)
