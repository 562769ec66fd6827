"""The tracker and the log writer keep a frame's freed temporaries mapped for the next frame (cell.heap)."""

import subprocess
import sys

import pytest

#: a frame's worth of temporaries: eight 512 KiB arrays, written, then all freed; the page
#: faults of the later frames are counted
FRAMES = """
import resource, sys, threading
import numpy as np
from cell.heap import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
def frame():
    arrays = [np.ones(1 << 16) for _ in range(8)]
    del arrays
def frames():
    frame()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(20):
        frame()
    print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
if sys.argv[2] == "main":
    frames()
else:
    thread = threading.Thread(target=frames)
    thread.start()
    thread.join()
"""


def _faults(mode: str, thread: str) -> int:
    out = subprocess.run([sys.executable, "-c", FRAMES, mode, thread], capture_output=True, text=True, check=True)
    return int(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
@pytest.mark.parametrize("thread", ["main", "worker"])  # the tracker's thread; a thread's own arena (the writer's)
def test_freed_frame_memory_is_reused_without_page_faults(thread):
    default, kept = _faults("default", thread), _faults("keep", thread)
    assert default > 20 * 8 * 100  # glibc returns the freed blocks: they fault in on every frame
    assert kept < 100
