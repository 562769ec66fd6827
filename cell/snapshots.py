"""Build the dashboard's snapshot from what the supervisor knows (read-only)."""

from __future__ import annotations

import time

import numpy as np

from cell.dashboard import CameraSummary, RobotSummary, Snapshot, TrackerSummary

_PHASES = {0: "waiting for START", 1: "moving", 2: "path finished", 3: "stopped"}


def _percentile(values, q: float) -> float:
    return float(np.percentile(np.fromiter(values, float), q)) if len(values) else float("nan")


def _fps(times_s) -> float:
    if len(times_s) < 2:
        return float("nan")
    span = times_s[-1] - times_s[0]
    return (len(times_s) - 1) / span if span > 0 else float("nan")


class LatestSnapshot:
    """The supervisor's `on_change`: keeps a recent snapshot for the dashboard, cheaply.

    The supervisor reports a change on every frame, but the dashboard shows two
    screens a second; building a snapshot (percentiles over the recent replies and
    shapes) on every frame cost the tracking loop about half a millisecond. A frame
    refreshes it at most every `min_interval_s`; a state change or a new event at
    once, so what the operator reads is never behind the job's own story.
    """

    def __init__(self, min_interval_s: float = 0.25, clock=time.monotonic):
        self.min_interval_s = min_interval_s
        self._clock = clock
        self._snapshot: Snapshot | None = None
        self._built_s = float("-inf")
        self._key: tuple | None = None

    def __call__(self, supervisor, *, force: bool = False) -> None:
        events = supervisor.telemetry.events
        key = (supervisor.state, events[-1] if events else None)
        now = self._clock()
        if force or key != self._key or now - self._built_s >= self.min_interval_s:
            self._snapshot, self._built_s, self._key = snapshot_of(supervisor), now, key

    def get(self) -> Snapshot:
        if self._snapshot is None:
            raise LookupError("no snapshot published yet")
        return self._snapshot


def snapshot_of(supervisor) -> Snapshot:
    """A frozen picture of the job now; called on the supervisor's thread."""
    tel, parts, job = supervisor.telemetry, supervisor.parts, supervisor.job
    reply, shape = tel.last_reply, tel.last_shape
    robot = RobotSummary(
        address=parts.robot_address,
        phase=_PHASES.get(reply.phase, str(reply.phase)) if reply else "",
        rtt_last_ms=reply.rtt_ms if reply else float("nan"),
        rtt_p50_ms=_percentile(tel.rtt_ms, 50),
        right_base_mm=tuple(float(v) for v in reply.right_base_m * 1000) if reply else None,
        left_base_mm=tuple(float(v) for v in reply.left_base_m * 1000) if reply else None,
        requests=tel.requests,
    )
    camera = CameraSummary(description=getattr(parts.camera, "description", ""),
                           fps_measured=_fps(tel.frame_times_s), frames=tel.frames,
                           dropped=getattr(parts.camera, "frames_dropped", 0))
    counts = tel.status_counts
    tracker = TrackerSummary(
        status=shape.status if shape else "",
        counts=dict(shape.counts) if shape else {},
        amse_xy_cm2=shape.amse_xy_cm2 if shape else float("nan"),
        amse_xz_cm2=shape.amse_xz_cm2 if shape else float("nan"),
        **{f"{name}_mm": getattr(shape, f"{name}_m") * 1e3 if shape else float("nan")
           for name in ("length", "held_length", "unseen")},
        latency_p50_ms=_percentile(tel.latency_ms, 50),
        latency_p99_ms=_percentile(tel.latency_ms, 99),
        frames_tracked=counts.get("tracked", 0), frames_degraded=counts.get("degraded", 0),
        frames_lost=counts.get("lost", 0),
    )
    return Snapshot(job_name=job.name, dlo=job.dlo, state=supervisor.state, state_path=tuple(tel.state_path),
                    robot=robot, camera=camera, tracker=tracker,
                    shape_base_m=shape.points_base_m if shape is not None else np.empty((0, 3)),
                    events=tuple(tel.events)[-8:],
                    elapsed_s=supervisor.clock() - tel.started_monotonic_s,
                    log_path=str(parts.log.path), description=job.description)
