"""The scoreboard: accuracy against the simulated cell's truth and time per frame, per job, scenario and method.

    ./dev bench accuracy [--frames 30 | --rate HZ] [--workers N | --scheduler ADDRESS | --no-dask]
                         [--jobs NAME ...] [--scenarios NAME ...] [--methods NAME ...] [--methods=-NAME]

For every job in jobs/ and every scenario (bench/scoreboard/scenarios.py: clean, a hand
sliding along the DLO, a box on it, the arm over one end, a box of the DLO's colour above
it, one touching it without and with a reference run, same-kind DLOs on the table; the
DLO4-6 jobs carry the translucent hoses' depth holes), renders the run's frames (30 per
run, or with --rate HZ at that rate, as `cell run` tracks them at the camera's) on the
simulated cell (robot simulator trajectory and residual error, synthetic D435i through
pyrealsense2's software device, ArUco calibration), runs every method on the same frames
(bench/scoreboard/methods.py: the thesis, each improvement alone, the job's default, the
CPD peer) and measures each frame against the true centreline between the grippers.
Prints the tables; on a full run (no --jobs/--scenarios) it also rewrites the generated
blocks and figures of docs/results.md (or --docs PATH). Everything is seeded: two runs
print the same accuracy numbers (times differ with the machine's load), on Dask or not.
The per-frame records go to out/accuracy/frames.csv.

Each job x scenario is one task (bench/scoreboard/parallel.py): by default on a local
Dask cluster of one worker process per core (--workers N for another count), on a
running Dask scheduler with --scheduler ADDRESS, or one after the other in this process
with --no-dask.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy, open3d and scikit-learn start their thread pools

import argparse  # noqa: E402
import csv  # noqa: E402
import dataclasses  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.scoreboard import plots, report  # noqa: E402
from bench.scoreboard.docs import update_blocks  # noqa: E402
from bench.scoreboard import last_shapes, parallel  # noqa: E402
from bench.scoreboard.evaluate import FrameRecord  # noqa: E402
from bench.scoreboard.methods import BY_NAME as METHODS_BY_NAME  # noqa: E402
from bench.scoreboard.methods import METHODS  # noqa: E402
from bench.scoreboard.scenarios import BY_NAME as SCENARIOS_BY_NAME  # noqa: E402
from bench.scoreboard.scenarios import SCENARIOS  # noqa: E402

COMMAND = "./dev bench accuracy"
FRAMES_JOB, FRAMES_SCENARIOS = "quadratic_dlo8", ("clean", "hand", "touching", "touching+ref")
FRAMES_METHODS = ("thesis", "polynomial", "curve", "cpd")
#: the project's trackers that the acceptance bounds apply to (the default and the curve model), the
#: default without the grippers' directions (what a protocol version 1 controller gives) and with the
#: holes filled from the left (librealsense's filter, the default before the farther end)
TRACKERS = ("default", "curve", "positions-only", "-farther")
#: the shapes a polynomial along the grippers cannot follow: their last frames are drawn, per method
SHAPE_EXPERIMENTS, SHAPES_METHODS = ("loop", "s_curve", "u_hanging", "twist_3d"), ("thesis", "polynomial", "curve", "cpd")
SCENARIO_GROUPS = (
    ("Each improvement alone over the thesis; bars: mean over the jobs, ticks: the worst job",
     ("thesis", "+outliers", "+axis", "+band", "+gate", "default")),
    ("The default with one improvement taken out (or the band added), and the CPD peer",
     ("default", "-outliers", "-axis", "-gate", "-blobs", "-stiffness", "default+band", "cpd")))


def run(job_paths, scenario_names, method_names, frames, workers=None, scheduler=None, dask=True, rate_hz=None):
    """Every job x scenario as one task, on Dask (a local cluster or `scheduler`) or in this process."""
    tasks = parallel.tasks_for(job_paths, scenario_names, method_names, frames, rate_hz)

    def progress(done):
        print(f"  {done.task.name}: {len(done.records)} frame results in {done.seconds:.0f} s", flush=True)

    if not dask:
        return parallel.run_in_process(tasks, progress)
    return parallel.run_on_dask(tasks, workers, scheduler, progress)


def write_csv(records, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    names = [f.name for f in dataclasses.fields(records[0])]
    with path.open("w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow(names)
        for r in records:
            writer.writerow([getattr(r, n) for n in names])


def read_csv(path: Path):
    kinds = {f.name: f.type for f in dataclasses.fields(FrameRecord)}
    convert = {"int": int, "float": float, "str": str}
    with path.open(newline="") as source:
        return [FrameRecord(**{k: convert[kinds[k]](v) for k, v in row.items()}) for row in csv.DictReader(source)]


def tables(records, scenarios, methods):
    runs = report.summaries(records)
    jobs = list(dict.fromkeys(r.job for r in records))
    jobs_meta = list(dict.fromkeys((r.job, r.experiment) for r in records))
    out = [report.headline(runs, scenarios, methods)]
    out.append(report.criteria(runs, scenarios, TRACKERS))
    out += [report.matrix(runs, jobs, scenarios, m, m in TRACKERS) for m in (*TRACKERS, "thesis", "cpd")
            if any(x.name == m for x in methods)]
    if any(m.name == "cpd" for m in methods):
        out.append(report.versus_peer(runs, jobs, scenarios))
    out += [report.statuses(runs, scenarios, methods), report.amse(runs, jobs_meta, scenarios),
            *report.timing(runs, records, jobs, methods)]
    return runs, out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sampling = parser.add_mutually_exclusive_group()
    sampling.add_argument("--frames", type=int, default=30, help="frames per run, evenly along path and hold")
    sampling.add_argument("--rate", type=float, default=None, metavar="HZ",
                          help="frames evenly along path and hold at least this often (30: the camera's rate)")
    parser.add_argument("--workers", type=int, default=parallel.default_workers(),
                        help="worker processes of the local Dask cluster, each pinned to a core (default: one per core)")
    parser.add_argument("--scheduler", help="address of a running Dask scheduler to use instead of a local cluster")
    parser.add_argument("--no-dask", action="store_true", help="run every task in this process, one after the other")
    parser.add_argument("--jobs", nargs="*", help="job names (default: every file in jobs/)")
    parser.add_argument("--scenarios", nargs="*", choices=list(SCENARIOS_BY_NAME), help="default: all")
    # extend: a leave-one-out name starts with '-', so it is given as --methods=-NAME, beside the others
    parser.add_argument("--methods", nargs="+", action="extend", choices=list(METHODS_BY_NAME),
                        help="default: all; names starting with '-' as --methods=-NAME (repeatable)")
    parser.add_argument("--docs", type=Path, default=None,
                        help="Markdown file to update (default on a full run: docs/results.md)")
    parser.add_argument("--csv", type=Path, default=ROOT / "out" / "accuracy" / "frames.csv")
    parser.add_argument("--from-csv", type=Path, default=None,
                        help="tables and figures from the records of an earlier run (and the last frames' shapes "
                             "saved beside them), without running again")
    args, unknown = parser.parse_known_args()
    if unknown:
        dashed = [a for a in unknown if a in METHODS_BY_NAME]
        parser.error(f"a method whose name starts with '-' is given as {' '.join('--methods=' + a for a in dashed)}"
                     if dashed else f"unrecognized arguments: {' '.join(unknown)}")
    job_paths = sorted((ROOT / "jobs").glob("*.yaml"))
    if args.jobs:
        job_paths = [p for p in job_paths if p.stem in args.jobs]
    scenarios = [SCENARIOS_BY_NAME[n] for n in args.scenarios] if args.scenarios else list(SCENARIOS)
    methods = [METHODS_BY_NAME[n] for n in args.methods] if args.methods else list(METHODS)
    full = not (args.jobs or args.scenarios or args.methods)
    docs = args.docs or (ROOT / "docs" / "results.md" if full else None)
    t0 = time.perf_counter()
    print(f"accuracy bench: {len(job_paths)} jobs x {len(scenarios)} scenarios x {len(methods)} methods, "
          + (f"frames at {args.rate:g} Hz, " if args.rate else f"{args.frames} frames per run, ")
          + (f"from {args.from_csv}" if args.from_csv else "in this process" if args.no_dask else
             f"on Dask at {args.scheduler}" if args.scheduler else f"on a local Dask cluster of {args.workers} workers"))
    if args.from_csv:
        records = read_csv(args.from_csv)
        shapes = last_shapes.load(_shapes_path(args.from_csv))
        args.frames = 1 + max(r.k for r in records)
    else:
        results = run(job_paths, [s.name for s in scenarios], [m.name for m in methods], args.frames, args.workers,
                      args.scheduler, not args.no_dask, args.rate)
        records, shapes = parallel.records_of(results), [done.last for done in results]
        write_csv(records, args.csv)
        last_shapes.save(shapes, _shapes_path(args.csv))
    elapsed = time.perf_counter() - t0
    runs, out = tables(records, scenarios, methods)
    for table in out:
        print("\n" + report.text(table))
    misses = [(j, s) for (j, s, m), v in runs.items()
              if m == "default" and SCENARIOS_BY_NAME[s].bounded and not report.within_bounds(v)]
    print(f"\n{len(records)} frame results in {elapsed:.0f} s; per-frame records: {args.csv}")
    print(f"default tracker outside {report.MEAN_BOUND_MM:g} mm mean / {report.MAX_BOUND_MM:g} mm max on "
          f"{len(misses)} bounded runs" + (": " + ", ".join(f"{j}/{s}" for j, s in misses) if misses else ""))
    if docs is not None:
        write_docs(docs, records, shapes, runs, out, scenarios, methods, _command(args, docs, full),
                   f"frames at {args.rate:g} Hz" if args.rate else f"{args.frames} frames")
        print(f"wrote {docs} and its figures")
    return 0


def _shapes_path(csv: Path) -> Path:
    return csv.with_name(csv.stem + "_last_shapes.npz")


def _command(args, docs: Path, full: bool) -> str:
    """The command line that runs this again and writes `docs`."""
    line = COMMAND + (f" --rate {args.rate:g}" if args.rate else "" if args.frames == 30 else f" --frames {args.frames}")
    for flag, names in (("--jobs", args.jobs), ("--scenarios", args.scenarios), ("--methods", args.methods)):
        plain, dashed = [n for n in names or () if not n.startswith("-")], [n for n in names or () if n.startswith("-")]
        line += f" {flag} {' '.join(plain)}" if plain else ""
        line += "".join(f" {flag}={n}" for n in dashed)
    if not full:
        line += f" --docs {docs.resolve().relative_to(ROOT) if docs.resolve().is_relative_to(ROOT) else docs}"
    return line


def _shown(methods, names):
    """The methods of `names` that ran; the default stands for the curve model (the same tracker)
    where only it ran."""
    ran = {m.name for m in methods}
    wanted = [("default" if n == "curve" and n not in ran else n) for n in names]
    return [m for m in methods if m.name in wanted]


def write_docs(docs: Path, records, shapes, runs, out, scenarios, methods, command: str, per_run: str) -> None:
    figures = docs.with_suffix("")  # docs/results.md: docs/results/
    figures.mkdir(parents=True, exist_ok=True)
    by_name = {m.name: m for m in methods}
    groups = [(title, [by_name[n] for n in names if n in by_name]) for title, names in SCENARIO_GROUPS]
    plots.scenario_errors(runs, scenarios, [g for g in groups if g[1]], figures / plots.SCENARIO_PLOT)
    shown = [s for s in FRAMES_SCENARIOS if s in {x.name for x in scenarios}]
    plots.frame_errors(records, FRAMES_JOB, shown, _shown(methods, FRAMES_METHODS), figures / plots.FRAMES_PLOT)
    plots.latency(records, methods, figures / plots.LATENCY_PLOT)
    experiments = dict((r.job, r.experiment) for r in records)
    drawn = [s for s in shapes if s.scenario == "clean" and experiments.get(s.job) in SHAPE_EXPERIMENTS]
    if drawn:
        plots.shapes_tracked(drawn, _shown(methods, SHAPES_METHODS), figures / plots.SHAPES_PLOT)
    blocks = {t.name: report.markdown(t) for t in out}
    blocks["command"] = (f"    {command}\n\n{len(records)} frame results: {len({r.job for r in records})} jobs x "
                         f"{len(scenarios)} scenarios x {len(methods)} methods x {per_run}.")
    update_blocks(docs, blocks)


if __name__ == "__main__":
    sys.exit(main())
