"""How much of the interpreter lock each of the log writer's native steps takes from the loop.

    ./dev bench lock_share [--seconds 1.0] [--rounds 3]

A Python thread counts in a tight loop (the stand-in for the tracker's Python between
its native calls) while a second thread runs one of the writer's steps over and over
on a synthetic 848x480 frame: the PNG of the colour image (fpng), zstd-1 of the depth
image, ISA-L's CRC-32 and sha256 over both. The count beside each step, against the
count beside a thread that only sleeps (same run), is the share of the lock the step
leaves the loop: 1.0 for a step that releases the lock while it works, about 0.5 for
one that holds it. On 2 cores both threads have a core of their own.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import sys
import threading
import time
from pathlib import Path

import zstandard
from isal import isal_zlib

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from frames import synthetic_frames  # noqa: E402

from cell.joblog.foxglove import png_bgr8  # noqa: E402


def steps(color_bgr, depth_z16) -> dict:
    depth, both = depth_z16.tobytes(), color_bgr.tobytes() + depth_z16.tobytes()
    zstd1 = zstandard.ZstdCompressor(level=1)
    return {
        "sleep (baseline)": lambda: time.sleep(0.002),
        "PNG of the colour (fpng)": lambda: png_bgr8(color_bgr),
        "zstd-1 of the depth": lambda: zstd1.compress(depth),
        "CRC-32 of both (ISA-L)": lambda: isal_zlib.crc32(both),
        "sha256 of both": lambda: hashlib.sha256(both).digest(),
    }


def count_beside(step, seconds: float) -> int:
    stop = threading.Event()

    def repeat():
        while not stop.is_set():
            step()

    worker = threading.Thread(target=repeat, daemon=True)
    worker.start()
    n, end = 0, time.perf_counter() + seconds
    while time.perf_counter() < end:
        for _ in range(1000):
            n += 1
    stop.set()
    worker.join()
    return n


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0, help="counting time per step and round")
    parser.add_argument("--rounds", type=int, default=3, help="rounds, taking turns (medians)")
    args = parser.parse_args()
    color, depth = synthetic_frames(848, 480, 1)[0]
    named = steps(color, depth)
    counts = {name: [] for name in named}
    for _ in range(args.rounds):
        for name, step in named.items():
            counts[name].append(count_beside(step, args.seconds))
    base = statistics.median(counts["sleep (baseline)"])
    print(f"lock_share: a counting Python thread beside each step, {args.rounds} rounds of {args.seconds:g} s")
    for name, values in counts.items():
        share = statistics.median(values) / base
        print(f"  {name:28s} {statistics.median(values) / args.seconds / 1e6:8.1f} M counts/s  {share:5.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
