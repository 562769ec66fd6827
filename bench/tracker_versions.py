"""The tracker's per-frame path of this checkout against another one, taking turns on one core.

    ./dev bench tracker_versions --baseline DIR [--passes 24] [--clock cpu|wall] [--size 848x480]

DIR is another checkout of the project (`git worktree add DIR main`, or `git archive main |
tar -x -C DIR`). Each checkout runs in a process of its own (its own imports and its own
malloc state), both pinned to the same core; they track the frames of `bench/tracker.py`
(DLO7 along the quadratic path) pass by pass in turns, ABBA, so that load from elsewhere
falls on both alike. Per stage and model (the job defaults: the curve model, and the
polynomial), p50 and p99 of each and baseline / this. `--clock cpu` times the thread's CPU
time (steadier on a loaded machine; page faults included), `wall` what `Tracker` reports.
Every Shape but its latencies is compared between the two: the line says whether they are
identical.
"""

from __future__ import annotations

import os

# before numpy: each checkout's process imports this module again (spawn), and numpy's BLAS
# starts its threads at import
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import multiprocessing as mp  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MODELS = ("curve", "polynomial")


def worker(root: str, conn, size: tuple[int, int], frames: int, model: str, clock_name: str) -> None:
    """Track the bench's frames with `root`'s code, one pass per "go"; send the latencies and
    the Shapes' outputs back."""
    sys.path[:0] = [root, os.path.join(root, "bench"), os.path.join(root, "tests", "tracker")]
    import time

    import cv2

    cv2.setNumThreads(1)
    os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    import cell
    import tracker as bench
    from cell.tracker import Tracker

    if not Path(cell.__file__).resolve().is_relative_to(Path(root).resolve()):
        raise SystemExit(f"{root}: imported cell from {cell.__file__}")

    rig, pairs = bench.motion(*size, frames)
    params = bench.job_default_params(bench.ts.params_for("DLO7", (0.38, 0.49))).replace(shape_model=model)
    tracker = Tracker(params, rig.calibration, clock=time.thread_time if clock_name == "cpu" else time.perf_counter)
    for frame, reply in pairs:  # warm-up
        tracker.track(frame, reply)
    conn.send("ready")
    while conn.recv() == "go":
        shapes = [tracker.track(frame, reply) for frame, reply in pairs]
        conn.send([(dict(s.latency_ms), (s.status, s.message, s.counts, s.points_cam_m, s.pixels)) for s in shapes])


def same(a, b) -> bool:
    return a[:3] == b[:3] and np.array_equal(a[3], b[3]) and np.array_equal(a[4], b[4], equal_nan=True)


def compare(baseline: str, size, frames: int, model: str, passes: int, clock_name: str) -> None:
    roots = {"baseline": baseline, "this": str(ROOT)}
    conns, procs = {}, {}
    for name, root in roots.items():
        ours, theirs = mp.Pipe()
        procs[name] = mp.Process(target=worker, args=(root, theirs, size, frames, model, clock_name))
        procs[name].start()
        conns[name] = ours
    for name in roots:
        if conns[name].recv() != "ready":
            raise SystemExit(f"the {name} checkout did not start")
    latencies = {name: {} for name in roots}
    identical = True
    for i in range(passes):
        got = {}
        for name in (("baseline", "this") if i % 2 else ("this", "baseline")):
            conns[name].send("go")
            got[name] = conns[name].recv()
            for lat, _ in got[name]:
                for stage, ms in lat.items():
                    latencies[name].setdefault(stage, []).append(ms)
        identical &= all(same(a[1], b[1]) for a, b in zip(got["baseline"], got["this"]))
    for name in roots:
        conns[name].send("stop")
        procs[name].join()
    print(f"\n{size[0]}x{size[1]}, shape_model {model}: {passes} passes of {frames} frames each, {clock_name} time; "
          f"outputs {'identical' if identical else 'DIFFER'}")
    for stage, this in latencies["this"].items():
        base = latencies["baseline"][stage]
        b50, b99 = np.percentile(base, [50, 99])
        t50, t99 = np.percentile(this, [50, 99])
        if b99 == 0 and t99 == 0:
            continue  # a stage that did not run (occlusion without a reference run)
        print(f"  {stage:11s} baseline p50 {b50:6.2f} p99 {b99:6.2f} ms | this p50 {t50:6.2f} p99 {t99:6.2f} ms | "
              f"baseline / this {b50 / t50:5.2f}x at p50, {b99 / t99:5.2f}x at p99")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", required=True, help="another checkout of the project")
    parser.add_argument("--passes", type=int, default=24, help="passes over the frames, each checkout")
    parser.add_argument("--frames", type=int, default=8, help="distinct frames")
    parser.add_argument("--clock", choices=("cpu", "wall"), default="cpu")
    parser.add_argument("--size", default="848x480", help="WIDTHxHEIGHT (848x480 or 1280x720)")
    args = parser.parse_args()
    baseline = Path(args.baseline).resolve()
    if not (baseline / "cell" / "tracker" / "pipeline.py").is_file():
        print(f"tracker_versions: {baseline} is not a checkout of the project (no cell/tracker/pipeline.py)",
              file=sys.stderr)
        return 2
    try:
        size = tuple(int(v) for v in args.size.lower().split("x"))
    except ValueError:
        size = ()
    if len(size) != 2:
        print(f"tracker_versions: --size must be WIDTHxHEIGHT, got {args.size!r}", file=sys.stderr)
        return 2
    mp.set_start_method("spawn")
    print(f"tracker versions: {baseline} (baseline) against {ROOT} (this), one core, taking turns")
    for model in MODELS:
        compare(str(baseline), size, args.frames, model, args.passes, args.clock)
    return 0


if __name__ == "__main__":
    sys.exit(main())
