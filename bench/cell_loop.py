"""`cell run` on recordings of the synthetic cell: the whole loop's cost against the tracker's own.

    ./dev bench cell_loop [--frames 150] [--sizes 848x480,1280x720] [--variants NAME,...] [--rounds 3]
                          [--baseline REV]

Per size, once: a RealSense recording (.db3) of `--frames` frames of the simulated
cell (grippers where the bench job's path starts) and a calibration of the simulated
camera at that size. The recording holds the images as the camera delivered them,
as a live D435i hands them over; `f2+zrec` plays one made with librealsense's
recorder default, lossless compression, whose decoding costs 12 to 14 ms of CPU a
848x480 frame (docs/supervisor.md). The job is the main one from its second
waypoints, where the hose is bent and tracked (`sized_job`), with its arms all but
still (0.1 mm/s, so the robot reports the grippers the recording shows) and a long
hold: the end of the recording ends each run. Then per variant (a column; VARIANTS below) `cell run JOB
--camera REC.db3` in a process of its own until the recording ends; variants with
the dashboard run under a pseudo-terminal of 150x50, so it renders as for an operator;
`f2+live` runs with `--live` and a Foxglove viewer in a process of its own, subscribed to
every channel and reading everything (tests/live/viewer.py); `f2+server` with `--live` and
no viewer.
`--baseline REV` adds, per variant, a column `NAME@REV`: the same run with the cell's
code of git revision REV (exported into a scratch folder, first on PYTHONPATH), for a
before/after in one run.
The variants take turns, `--rounds` times, and each number is the median over the
rounds: on a shared machine the load changes from one run to the next.

From each run's log: frames/s (frames over the span of their log times), the loop's
ms per frame, the in-loop tracker p50/p99 (each shape's total latency) and log bytes
per frame. The tracker's own time: the same logged frames and replies replayed in this
process by the tracker the log was made with (`cell replay`'s, which also proves the
replay bit-exact), once a round, on that round's first log (so under the round's
load), medians over the rounds (its Tracker sets up this process's heap as `cell
run`'s, cell/heap.py). Writer CPU ms per frame: the run's frames written again through
JobLogWriter in the variant's format and code, in a process of its own whose heap is
set up the same way, the writer's CPU time over the frames. For a format 2 log of the
camera's YUYV colour, the same frames are written once more with the colour as a PNG of
its BGR (how format 2 logged colour before), for the writer's CPU and the bytes of both
on the same frames.

Targets (848x480, full log): >= 90 frames/s; loop ms per frame <= 2.5x the tracker's
own mean; in-loop p99 <= 2x the standalone p99; with the dashboard >= 95 % of the
frames/s without; 1280x720 with the dashboard >= 30 frames/s; writer <= 5 ms CPU per
848x480 frame; format 2's bytes <= 0.75x format 1's; with a live viewer >= 95 % of the
frames/s without. Each target's number is printed with whether it is met (the variants
it needs must be among the columns). The machine may be shared: read the ratios within
one run.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import pty
import shutil
import socket
import struct
import subprocess
import sys
import tempfile
import termios
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "faults"))

from cell.commands.replay import tracker_from_log  # noqa: E402
from cell.joblog import read_log  # noqa: E402
from cell.joblog.replay import replay  # noqa: E402
from faults_helpers import MAIN_JOB, record_simulated_cell  # noqa: E402


@dataclass(frozen=True)
class Variant:
    """One column: how `cell run` is started."""

    name: str
    log_format: int = 2
    dashboard: bool = False
    extra: tuple[str, ...] = ()  # more `cell run` options (e.g. a live viewer)
    live: bool = False  # `--live` with a viewer (its own process) subscribed to every channel, reading all
    code: Path = ROOT  # the cell's code this column runs (a baseline revision's export)
    #: "raw": the recording's images stored as the camera delivered them, as a live D435i hands them over;
    #: "compressed": librealsense's lossless compression (its recorder's default), decoded again on playback
    recording: str = "raw"


VARIANTS = (
    Variant("f2", 2, False),
    Variant("f2+dash", 2, True),
    Variant("f2+live", 2, False, live=True),
    Variant("f2+server", 2, False, extra=("--live", "0")),  # the live view serving no viewer
    Variant("f2+zrec", 2, False, recording="compressed"),
    Variant("f1", 1, False),
    Variant("f1+dash", 1, True),
)


@dataclass
class Row:
    """What one run measured."""

    exit_code: int
    message: str
    frames: int = 0
    tracked: int = 0  # frames whose shape is "tracked" (not degraded or lost)
    fps: float = float("nan")
    loop_ms: float = float("nan")
    p50_ms: float = float("nan")
    p99_ms: float = float("nan")
    bytes_per_frame: float = float("nan")
    writer_cpu_ms: float = float("nan")
    #: format 2 logs of YUYV frames: the writer's CPU and the log's bytes had it logged the colour as a PNG
    png_writer_cpu_ms: float = float("nan")
    png_bytes_per_frame: float = float("nan")
    rtt_p50_ms: float = float("nan")  # the robot's GRIPPERS round trip, as the loop measured it
    rtt_p99_ms: float = float("nan")
    log: Path | None = None
    extra: dict = field(default_factory=dict)


#: The bench's job: the main job at another size, its arms all but still (as the recording's grippers) and a
#: hold long enough that the end of the recording, not the path, ends the job.
_BENCH_JOB = (("speed_mm_s: 20.0", "speed_mm_s: 0.1"), ("orientation_speed_deg_s: 10.0", "orientation_speed_deg_s: 0.1"),
              ("hold_s: 2.0", "hold_s: 600.0"))


def sized_job(folder: Path, width: int, height: int) -> Path:
    """The bench's job at this size. Its path starts at the main job's second waypoints, where the hose is
    bent: at the first it lies straight, and a straight metallic hose returns almost no depth to the
    synthetic D435i (198 of 199 frames degraded), which would time the tracker on next to no points."""
    text = MAIN_JOB.read_text(encoding="utf-8")
    for old, new in _BENCH_JOB + (("width_px: 848", f"width_px: {width}"), ("height_px: 480", f"height_px: {height}")):
        assert old in text, f"{MAIN_JOB} no longer holds {old!r}"
        text = text.replace(old, new)
    job = yaml.safe_load(text)
    for arm in ("right", "left"):
        job["path"][arm] = job["path"][arm][1:]
    path = folder / f"quadratic_dlo8_{width}x{height}.yaml"
    path.write_text(yaml.safe_dump(job, sort_keys=False), encoding="utf-8")
    return path


def run_cell(argv: list[str], dashboard: bool, code: Path = ROOT) -> tuple[int, str]:
    """`cell ARGV` in its own process, the cell's code from `code`; with the dashboard on a pseudo-terminal.
    (exit code, its last lines)."""
    command = [sys.executable, "-m", "cell.cli", *argv]
    env = dict(os.environ, PYTHONPATH=str(code))  # `-m` puts the working folder first: it is `code` too
    if not dashboard:
        done = subprocess.run(command, cwd=code, env=env, capture_output=True, text=True)
        return done.returncode, (done.stdout + done.stderr)[-600:]
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 50, 150, 0, 0))
    child = subprocess.Popen(command, cwd=code, env=dict(env, TERM="xterm-256color"), stdin=slave, stdout=slave,
                             stderr=slave, close_fds=True)
    os.close(slave)
    chunks: list[bytes] = []

    def drain() -> None:
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    code = child.wait()
    reader.join(timeout=5)
    os.close(master)
    return code, b"".join(chunks).decode(errors="replace")[-600:]


def start_viewer(argv: list[str]) -> subprocess.Popen:
    """A Foxglove viewer (tests/live/viewer.py) in a process of its own, for `--live` added to `argv`:
    subscribed to every channel, reading everything, printing what it got per topic at the end."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    argv += ["--live", f"127.0.0.1:{port}"]
    return subprocess.Popen([sys.executable, str(ROOT / "tests" / "live" / "viewer.py"), f"ws://127.0.0.1:{port}"],
                            stdout=subprocess.PIPE, text=True)


#: The run's frames written again through JobLogWriter with the variant's code, in a process whose heap
#: is set up as `cell run`'s (cell/heap.py; revisions before it: the tracker's, which `cell run` made first).
_REWRITE = """
import sys
try:
    from cell.heap import keep_freed_memory
except ImportError:
    from cell.tracker.heap import keep_freed_memory
keep_freed_memory()
from cell.joblog.convert import convert
codec = {"color_codec": sys.argv[4]} if len(sys.argv) > 4 else {}
print(convert(sys.argv[1], sys.argv[2], log_format=int(sys.argv[3]), **codec).cpu_s)
"""


def writer_cpu_s(log: Path, copy: Path, log_format: int, code: Path, color_codec: str | None = None) -> float:
    """The CPU the writer's thread spends writing `log` again as `copy` (with the log's own colour codec, or
    `color_codec`), in a process of its own running the code at `code`."""
    done = subprocess.run([sys.executable, "-c", _REWRITE, str(log), str(copy), str(log_format)]
                          + ([color_codec] if color_codec else []), cwd=code,
                          env=dict(os.environ, PYTHONPATH=str(code)), capture_output=True, text=True, check=True)
    return float(done.stdout.split()[-1])


def measure(log: Path, row: Row, log_format: int, scratch: Path, code: Path = ROOT) -> None:
    contents = read_log(log)
    times = np.array(sorted(contents.frame_log_times_ns.values()), dtype=np.float64) / 1e9
    row.frames = len(contents.frames)
    row.tracked = sum(shape.status == "tracked" for shape in contents.shapes.values())
    if row.frames >= 2:
        row.fps = (row.frames - 1) / (times[-1] - times[0])
        row.loop_ms = 1000.0 / row.fps
    latencies = [s.latency_ms.get("total", sum(s.latency_ms.values())) for s in contents.shapes.values()]
    if latencies:
        row.p50_ms, row.p99_ms = (float(v) for v in np.percentile(latencies, [50, 99]))
    rtts = [reply.rtt_ms for reply in contents.grippers.values()]
    if rtts:
        row.rtt_p50_ms, row.rtt_p99_ms = (float(v) for v in np.percentile(rtts, [50, 99]))
    row.bytes_per_frame = log.stat().st_size / max(1, row.frames)
    copy = scratch / f"rewrite-{log_format}-{time.monotonic_ns()}.mcap"
    row.writer_cpu_ms = writer_cpu_s(log, copy, log_format, code) * 1000.0 / max(1, row.frames)
    copy.unlink()
    if log_format == 2 and code == ROOT and contents.frames and contents.frames[0].color_yuyv is not None:
        # the same frames with the colour as a PNG of its BGR, as before the log held the camera's YUYV
        row.png_writer_cpu_ms = writer_cpu_s(log, copy, 2, code, "png") * 1000.0 / max(1, row.frames)
        row.png_bytes_per_frame = copy.stat().st_size / max(1, row.frames)
        copy.unlink()


def standalone(log: Path) -> dict:
    """The tracker alone on the run's frames and replies, in this process: ms per frame, and replay exactness."""
    times: list[float] = []

    def make(head):
        track = tracker_from_log(head)

        def timed(frame, reply):
            start = time.perf_counter()
            shape = track(frame, reply)
            times.append((time.perf_counter() - start) * 1000.0)
            return shape
        return timed

    report = replay(log, make)
    values = np.array(times[2:] if len(times) > 4 else times)  # the first calls allocate
    return {"mean_ms": float(values.mean()), "p50_ms": float(np.percentile(values, 50)),
            "p99_ms": float(np.percentile(values, 99)), "identical": f"{report.identical}/{report.compared}"}


def bench_size(width: int, height: int, frames: int, variants: tuple[Variant, ...], rounds: int, folder: Path) -> None:
    job = sized_job(folder, width, height)
    t0 = time.perf_counter()
    recordings = {kind: record_simulated_cell(job, folder / f"cell_{width}x{height}_{kind}.db3", frames,
                                              compressed=kind == "compressed")
                  for kind in sorted({v.recording for v in variants})}
    calibration = folder / f"calibration_{width}x{height}.yaml"
    code, tail = run_cell(["calibrate", str(job), "--calibration", str(calibration)], dashboard=False)
    assert code == 0, tail
    print(f"\n{width}x{height}: {frames}-frame recording and calibration made in {time.perf_counter() - t0:.0f} s")
    runs: dict[str, list[Row]] = {v.name: [] for v in variants}
    alone_runs: list[dict] = []
    for round_ in range(rounds):
        for variant in variants:
            log_dir = folder / f"logs_{width}x{height}_{variant.name}_{round_}"
            argv = ["run", str(job), "--camera", str(recordings[variant.recording]), "--calibration", str(calibration), "--log-dir",
                    str(log_dir), "--log-format", str(variant.log_format), *variant.extra]
            if not variant.dashboard:
                argv.append("--no-dashboard")
            viewer = start_viewer(argv) if variant.live else None
            code, tail = run_cell(argv, variant.dashboard, variant.code)
            message = next((line.strip() for line in tail.splitlines() if line.strip().startswith("cell: ")),
                           tail[-120:])
            row = Row(code, message)
            if viewer is not None:
                row.extra["viewer"] = viewer.communicate(timeout=60)[0].strip()
                row.extra["live"] = next((line for line in tail.splitlines() if line.startswith("live view on")), "")
            logs = sorted(log_dir.glob("*.mcap"))
            if logs:
                row.log = logs[-1]
                measure(row.log, row, variant.log_format, folder, variant.code)
                # the tracker alone once a round, on the round's first log: under the same load as the round
                if len(alone_runs) == round_:
                    alone_runs.append(standalone(row.log))
                shutil.rmtree(log_dir)  # a log is about 1 MB a frame
            runs[variant.name].append(row)
    rows = {name: median_row(each) for name, each in runs.items()}
    alone = median_alone(alone_runs)
    table(rows, alone, width, height)
    targets(rows, alone, width, height)


def median_alone(runs: list[dict]) -> dict:
    """The tracker alone: each number the median over the rounds; replay exactness of every round."""
    if not runs:
        return {}
    out = {key: float(np.median([r[key] for r in runs])) for key in ("mean_ms", "p50_ms", "p99_ms")}
    out["identical"] = ", ".join(r["identical"] for r in runs)
    return out


def median_row(rows: list[Row]) -> Row:
    """Each number the median over the rounds; the exit code the worst, the log the first run's."""
    out = Row(max(r.exit_code for r in rows), next((r.message for r in rows if r.exit_code), rows[0].message),
              extra=rows[-1].extra)
    for name in ("frames", "tracked", "fps", "loop_ms", "p50_ms", "p99_ms", "bytes_per_frame", "writer_cpu_ms", "rtt_p50_ms",
                 "rtt_p99_ms", "png_writer_cpu_ms", "png_bytes_per_frame"):
        setattr(out, name, type(getattr(rows[0], name))(np.median([getattr(r, name) for r in rows])))
    return out


def table(rows: dict[str, Row], alone: dict, width: int, height: int) -> None:
    names = list(rows)
    cell = max(12, 2 + max(len(n) for n in names))
    line = lambda label, cells: print(f"  {label:34s}" + "".join(f"{c:>{cell}s}" for c in cells))  # noqa: E731
    line("", names)
    line("exit code", [str(rows[n].exit_code) for n in names])
    line("frames", [str(rows[n].frames) for n in names])
    line("  tracked", [str(rows[n].tracked) for n in names])
    line("frames/s", [f"{rows[n].fps:.1f}" for n in names])
    line("loop ms per frame", [f"{rows[n].loop_ms:.2f}" for n in names])
    mean = alone.get("mean_ms", float("nan"))
    line("  / tracker's own mean", [f"{rows[n].loop_ms / mean:.2f}x" for n in names])
    line("in-loop tracker p50 ms", [f"{rows[n].p50_ms:.2f}" for n in names])
    line("in-loop tracker p99 ms", [f"{rows[n].p99_ms:.2f}" for n in names])
    p99 = alone.get("p99_ms", float("nan"))
    line("  p99 / standalone p99", [f"{rows[n].p99_ms / p99:.2f}x" for n in names])
    line("robot round trip p50 / p99 ms", [f"{rows[n].rtt_p50_ms:.2f}/{rows[n].rtt_p99_ms:.1f}" for n in names])
    line("writer CPU ms per frame", [f"{rows[n].writer_cpu_ms:.2f}" for n in names])
    line("log kB per frame", [f"{rows[n].bytes_per_frame / 1e3:.0f}" for n in names])
    if any(np.isfinite(rows[n].png_bytes_per_frame) for n in names):
        line("  colour as PNG: writer CPU ms", [f"{rows[n].png_writer_cpu_ms:.2f}" for n in names])
        line("  colour as PNG: log kB", [f"{rows[n].png_bytes_per_frame / 1e3:.0f}" for n in names])
    if alone:
        print(f"  tracker alone on the same frames (each round's first log, medians): mean {alone['mean_ms']:.2f} ms, p50 {alone['p50_ms']:.2f}, "
              f"p99 {alone['p99_ms']:.2f} ms; replay identical {alone['identical']}")
    for name in names:
        if rows[name].exit_code != 0:
            print(f"  {name}: {rows[name].message}")
        if "viewer" in rows[name].extra:
            got = json.loads(rows[name].extra["viewer"] or "{}")
            print(f"  {name} (last round): the viewer received {sum(v['messages'] for v in got.values())} messages, "
                  f"{sum(v['bytes'] for v in got.values()) / 1e6:.0f} MB; {rows[name].extra['live']}")
    ratios = []
    pairs = [(a, b) for a in names for b in names if b == a + "+dash" or ("@" in a and b == a.replace("@", "+dash@"))]
    for plain, dash in pairs:
        ratios.append(f"{dash} / {plain} frames/s {rows[dash].fps / rows[plain].fps:.2f}")
    for name in names:
        now = name.partition("@")[0]
        if "@" in name and now in rows:
            ratios.append(f"{now} / {name} frames/s {rows[now].fps / rows[name].fps:.2f}")
    if "f2+live" in rows and "f2" in rows:
        ratios.append(f"f2+live / f2 frames/s {rows['f2+live'].fps / rows['f2'].fps:.2f} (target >= 0.95)")
    if "f1" in rows and "f2" in rows:
        ratios.append(f"f2 / f1 bytes {rows['f2'].bytes_per_frame / rows['f1'].bytes_per_frame:.2f}")
        ratios.append(f"f2 / f1 frames/s {rows['f2'].fps / rows['f1'].fps:.2f}")
    if ratios:
        print("  " + "; ".join(ratios))


def targets(rows: dict[str, Row], alone: dict, width: int, height: int) -> None:
    """Each target this size and these columns can judge: its number, its bound, met or not."""
    checks = []  # (what, number text, met)

    def check(what: str, value: float, bound: float, at_least: bool, unit: str = "") -> None:
        met = value >= bound if at_least else value <= bound
        checks.append((f"{what} {'>=' if at_least else '<='} {bound:g}{unit}", f"{value:.2f}{unit}", met))

    f2, dash = rows.get("f2"), rows.get("f2+dash")
    if (width, height) == (848, 480) and f2 is not None:
        check("f2 frames/s", f2.fps, 90, True)
        if alone:
            check("f2 loop ms / tracker's own mean", f2.loop_ms / alone["mean_ms"], 2.5, False, "x")
            check("f2 in-loop p99 / standalone p99", f2.p99_ms / alone["p99_ms"], 2.0, False, "x")
        check("f2 writer CPU ms per frame", f2.writer_cpu_ms, 5.0, False)
        if dash is not None:
            check("f2+dash / f2 frames/s", dash.fps / f2.fps, 0.95, True)
        if "f2+live" in rows:
            check("f2+live / f2 frames/s", rows["f2+live"].fps / f2.fps, 0.95, True)
        if "f1" in rows:
            check("f2 / f1 log bytes", f2.bytes_per_frame / rows["f1"].bytes_per_frame, 0.75, False)
    if (width, height) == (1280, 720) and dash is not None:
        check("f2+dash frames/s", dash.fps, 30, True)
    if checks:
        print(f"  targets at {width}x{height}:")
    for what, value, met in checks:
        print(f"    {what:44s} {value:>10s}  {'met' if met else 'NOT met'}")


def with_baseline(variants: tuple[Variant, ...], revision: str, folder: Path) -> tuple[Variant, ...]:
    """The variants, and each again on the cell's code at git `revision` (exported into `folder`)."""
    code = folder / "baseline"
    code.mkdir()
    archive = subprocess.run(["git", "archive", revision, "cell"], cwd=ROOT, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(code)], input=archive, check=True)
    return variants + tuple(replace(v, name=f"{v.name}@{revision}", code=code) for v in variants)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--sizes", default="848x480,1280x720")
    parser.add_argument("--rounds", type=int, default=3, help="runs of each variant, taking turns (medians)")
    parser.add_argument("--variants", default=",".join(v.name for v in VARIANTS),
                        help=f"columns, of {', '.join(v.name for v in VARIANTS)}")
    parser.add_argument("--baseline", metavar="REV", help="each variant again on the cell's code at git revision REV")
    args = parser.parse_args()
    chosen = tuple(v for v in VARIANTS if v.name in args.variants.split(","))
    print(f"cell_loop: {args.frames} frames per recording, variants {', '.join(v.name for v in chosen)}, "
          f"{args.rounds} rounds; "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="cell_loop_") as tmp:
        if args.baseline:
            chosen = with_baseline(chosen, args.baseline, Path(tmp))
        for size in args.sizes.split(","):
            width, height = (int(v) for v in size.split("x"))
            bench_size(width, height, args.frames, chosen, args.rounds, Path(tmp))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
