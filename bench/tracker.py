"""Tracker latency on one core: the pipeline against the literal transcription, same frames.

    ./dev bench tracker [--passes 12] [--literal-passes 2] [--frames 8] [--cpu N]

Renders a short motion of DLO7 along the quadratic path (tests/tracker/tracker_scene.py:
gripper fingers, arms above the band, a same-kind DLO on the table, the DLO's free end, the
D435's depth artefacts) at 848x480 and 1280x720, then times every stage of
`cell.tracker.Tracker` and of `cell.tracker.literal.track_literal` (librealsense's own
hole filling and align, full-frame OpenCV, a per-pixel deprojection loop, open3d,
scikit-learn) on the same frames, pinned to one core, and prints p50/p99 per stage, the
whole per-frame path and their ratio, and what a frame without a last shape costs. With
--accuracy it also prints the fitting-frame comparison of docs/tracker.md.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy, open3d and scikit-learn start their thread pools

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "tracker"))

import tracker_scene as ts  # noqa: E402
from cell.tracker import Tracker  # noqa: E402
from cell.tracker.literal import LibrealsenseCameraSide, track_literal  # noqa: E402

RESOLUTIONS = ((848, 480), (1280, 720))
TARGETS = {(848, 480): {"p99": 11.0}, (1280, 720): {"p50": 10.0, "p99": 16.0}}
#: the job defaults with the curve model (cell.tracker.curve): the whole per-frame path
CURVE_TARGETS = {(848, 480): {"p99": 6.0}, (1280, 720): {"p50": 10.0, "p99": 16.0}}
MIN_RATIO = 5.0


def motion(width, height, frames, seed=21):
    """Frames of the quadratic path: the grippers close in and the bow grows. The replies carry
    the DLO's direction at both grips, as the RAPID link's ORIENTATIONS gives them to `cell run`."""
    rig = ts.d435_rig(width, height)
    out = []
    for i, s in enumerate(np.linspace(0.0, 1.0, frames)):
        scene = ts.standard_scene("DLO7", seed=seed + i, right=(0.40, -0.22 + 0.04 * s, 0.12),
                                  left=(0.40, 0.22 - 0.04 * s, 0.12), bow_m=0.03 + 0.04 * s)
        frame, reply = ts.render(rig, scene, i, robot_error_m=(0.0008, 0.0008, 0.0025))
        axis = scene.dlo.axis_base_m
        right, left = (axis[1] - axis[0], axis[-1] - axis[-2])
        out.append((frame, dataclasses.replace(reply, right_tangent_base=right / np.linalg.norm(right),
                                               left_tangent_base=left / np.linalg.norm(left))))
    return rig, out


def stats(samples):
    a = np.asarray(samples)
    return float(np.percentile(a, 50)), float(np.percentile(a, 99))


def time_pipelines(rig, frames, configs, passes):
    """Per config (name: TrackerParams), the per-stage latencies of its own Tracker over `passes`
    passes of `frames`, the configs taking turns pass by pass: a machine that slows down or
    speeds up during the run (other work, the core's clock) then weighs on every config alike,
    where timing one after the other gave the same camera stage 0.8 ms more in the first."""
    trackers = {name: Tracker(params, rig.calibration) for name, params in configs.items()}
    for tracker in trackers.values():
        for frame, reply in frames:  # warm-up: first calls allocate and import lazily
            tracker.track(frame, reply)
    per_stage = {name: {} for name in configs}
    shapes = {}
    for _ in range(passes):
        for name, tracker in trackers.items():
            for frame, reply in frames:
                shapes[name] = tracker.track(frame, reply)
                for k, v in shapes[name].latency_ms.items():
                    per_stage[name].setdefault(k, []).append(v)
    return per_stage, shapes


def time_first_frames(rig, frames, params):
    """The whole per-frame path (ms) of each frame tracked without a last shape (the first frame of
    a job, a track lost): the curve model then starts from the spanning tree."""
    tracker = Tracker(params, rig.calibration)
    totals = []
    for frame, reply in frames:
        tracker.reset()
        totals.append(tracker.track(frame, reply).latency_ms["total"])
    return totals


def time_literal(rig, frames, params, passes):
    per_stage: dict[str, list] = {}
    with LibrealsenseCameraSide(frames[0][0]) as cam:
        track_literal(*frames[0], params, rig.calibration, cam)
        for _ in range(passes):
            for frame, reply in frames:
                t = time.perf_counter()
                result = track_literal(frame, reply, params, rig.calibration, cam)
                inject = (time.perf_counter() - t) * 1e3 - result.latency_ms["total"]
                for k, v in result.latency_ms.items():
                    per_stage.setdefault(k, []).append(v)
                per_stage.setdefault("(inject, not counted)", []).append(inject)
    return per_stage


def table(title, per_stage):
    print(f"  {title}")
    for k, v in per_stage.items():
        p50, p99 = stats(v)
        print(f"    {k:24s} p50 {p50:7.2f} ms   p99 {p99:7.2f} ms")


def job_default_params(params, **changes):
    """`params` with the options a job file sets by default (the project's preset), where
    they differ from the thesis: the stateful tube gate costs the most."""
    from cell.tracker import PRESETS

    return params.replace(**{**PRESETS["project"], **changes})


def latency(args):
    ok = True
    params = ts.params_for("DLO7", (0.38, 0.49))
    job_params = job_default_params(params)  # the job defaults (the project preset)
    for width, height in RESOLUTIONS:
        t0 = time.perf_counter()
        rig, frames = motion(width, height, args.frames)
        print(f"\n{width}x{height}: {len(frames)} frames rendered in {time.perf_counter() - t0:.1f} s; "
              f"pipeline {args.passes} passes, literal {args.literal_passes} passes")
        lit = time_literal(rig, frames, params, args.literal_passes)
        timed, shapes = time_pipelines(rig, frames, {"thesis": params, "curve": job_params,
                                                     "polynomial": job_params.replace(shape_model="polynomial")},
                                       args.passes)
        (fast, shape), (job_fast, job_shape), (poly_fast, poly_shape) = (
            (timed[name], shapes[name]) for name in ("thesis", "curve", "polynomial"))
        table("pipeline with the job defaults (axis, ratio 2.0, tube gate, the curve model)", job_fast)
        c50, c99 = stats(job_fast["total"])
        print(f"  job defaults (curve model): p50 {c50:.2f} / p99 {c99:.2f} ms; {job_shape.message}")
        first = time_first_frames(rig, frames, job_params)
        print(f"  job defaults, a frame without a last shape (a job's first, a lost track; not in the targets): "
              f"median {np.median(first):.2f} ms, max {max(first):.2f} ms over {len(first)} frames")
        table("pipeline with the job defaults and shape_model: polynomial", poly_fast)
        j50, j99 = stats(poly_fast["total"])
        print(f"  polynomial: p50 {j50:.2f} / p99 {j99:.2f} ms; {poly_shape.message}")
        table("pipeline (cell.tracker.Tracker)", fast)
        table("literal transcription (cell.tracker.literal)", lit)
        f50, f99 = stats(fast["total"])
        l50, l99 = stats(lit["total"])
        print(f"  whole per-frame path: pipeline p50 {f50:.2f} / p99 {f99:.2f} ms, literal p50 {l50:.2f} / "
              f"p99 {l99:.2f} ms; literal / pipeline = {l50 / f50:.1f}x at p50, {l99 / f99:.1f}x at p99")
        print(f"  last frame: {shape.message}; counts {shape.counts}")
        checks = [(f"{q} < {limit:g} ms", {"p50": f50, "p99": f99}[q] < limit) for q, limit in TARGETS[(width, height)].items()]
        checks += [(f"{q} < {limit:g} ms with the job defaults' polynomial", {"p50": j50, "p99": j99}[q] < limit)
                   for q, limit in TARGETS[(width, height)].items()]
        checks += [(f"{q} < {limit:g} ms with the job defaults (the curve model)", {"p50": c50, "p99": c99}[q] < limit)
                   for q, limit in CURVE_TARGETS[(width, height)].items()]
        checks.append((f">= {MIN_RATIO:g}x faster than the literal path", l50 / f50 >= MIN_RATIO))
        print(f"  job defaults (curve model): literal / curve = {l50 / c50:.1f}x at p50, {l99 / c99:.1f}x at p99")
        checks.append((f">= {MIN_RATIO:g}x faster than the literal path with the job defaults (the curve model)",
                       min(l50 / c50, l99 / c99) >= MIN_RATIO))
        for what, good in checks:
            print(f"  target {what}: {'met' if good else 'MISSED'}")
            ok &= good
    return ok


def accuracy(args):
    """Mean distance (mm) of the tracked curve to the true one, per fitting frame and camera yaw."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.linear_model import Lasso
    from sklearn.preprocessing import PolynomialFeatures

    from cell.tracker.fit import lasso_polyfit, vandermonde

    print("\nfitting frame: mean (max) distance to the true curve, mm; 'misses' = farthest true point from the curve")
    cases = (("DLO7", "quadratic", (0.38, 0.49), {}), ("DLO3", "sinusoid", (0.40, 0.49), {}),
             ("DLO1", "sinusoid_3d", (0.30, 0.49), {}))
    for dlo, kind, band, kw in cases:
        for yaw in (0, 30, 60, 90):
            a = np.radians(yaw)
            camera = ((0.31, 0.0, 0.54), (0.34, 0.0, 0.0), (np.sin(a), np.cos(a), 0.0))
            rig, scene, frame, reply = ts.cached(dlo_name=dlo, kind=kind, camera=camera, **kw)
            truth = ts.truth_cam_m(rig, scene)
            row = []
            for fit_frame in ("camera", "grippers"):
                shape = Tracker(ts.params_for(dlo, band, fit_frame=fit_frame), rig.calibration).track(frame, reply)
                if shape.status == "lost":
                    row.append(f"{fit_frame:8s} lost")
                    continue
                e = ts.distance_to_polyline(shape.points_cam_m, truth) * 1e3
                miss = ts.distance_to_polyline(truth, shape.points_cam_m).max() * 1e3
                row.append(f"{fit_frame:8s} {e.mean():6.2f} ({e.max():6.1f}) misses {miss:6.1f}")
            print(f"  {dlo} {kind:11s} camera yaw {yaw:2d} deg: " + " | ".join(row))
    # scikit-learn's coordinate descent against the exact minimiser, per origin of the x axis
    print("\nscikit-learn Lasso (thesis settings) vs the exact minimiser on the frames' clouds:")
    rig, frames = motion(848, 480, args.frames)
    params = ts.params_for("DLO7", (0.38, 0.49), fit_frame="grippers")
    with LibrealsenseCameraSide(frames[0][0]) as cam:
        clouds = [track_literal(frame, reply, params, rig.calibration, cam).fit_points for frame, reply in frames]
    for origin in ("midpoint", "right gripper"):
        worst, iters = 0.0, []
        for pts in clouds:
            x = pts[:, 0] - (pts[:, 0].min() if origin == "right gripper" else 0.0)
            v = PolynomialFeatures(4).fit_transform(x[:, None])
            xs = np.linspace(x.min(), x.max(), 100)
            for target in (pts[:, 1], pts[:, 2]):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    model = Lasso(alpha=1e-7, fit_intercept=False, max_iter=int(1e6)).fit(v, target)
                iters.append(model.n_iter_)
                exact = lasso_polyfit(x, target, 4, 1e-7)
                worst = max(worst, np.abs(vandermonde(xs, 4) @ (model.coef_ - exact)).max())
        print(f"  origin at the {origin:13s}: max difference of fitted points {worst * 1e3:.4f} mm, "
              f"coordinate-descent iterations median {int(np.median(iters))}, max {max(iters)}")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=8, help="distinct frames per resolution")
    parser.add_argument("--passes", type=int, default=12, help="passes over the frames, pipeline")
    parser.add_argument("--literal-passes", type=int, default=2, help="passes over the frames, literal path")
    parser.add_argument("--cpu", type=int, default=None, help="the core to pin to (default: the last allowed)")
    parser.add_argument("--accuracy", action="store_true", help="also print the fitting-frame comparison")
    args = parser.parse_args()
    cpu = args.cpu if args.cpu is not None else max(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {cpu})
    cv2.setNumThreads(1)
    print(f"tracker bench: pinned to core {cpu}, 1 thread for OpenCV, OpenMP and BLAS")
    ok = latency(args)
    if args.accuracy:
        accuracy(args)
    print("\nall latency targets met" if ok else "\nsome latency targets MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
