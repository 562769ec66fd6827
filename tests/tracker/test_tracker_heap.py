"""The tracker keeps a frame's freed temporaries mapped for the next frame (cell.tracker.heap)."""

import subprocess
import sys

import pytest

#: a frame's worth of temporaries: eight 512 KiB arrays, written, then all freed; the page
#: faults of the later frames are counted
FRAMES = """
import resource, sys
import numpy as np
from cell.tracker.heap import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
def frame():
    arrays = [np.ones(1 << 16) for _ in range(8)]
    del arrays
frame()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    frame()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def _faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", FRAMES, mode], capture_output=True, text=True, check=True)
    return int(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc")
def test_freed_frame_memory_is_reused_without_page_faults():
    default, kept = _faults("default"), _faults("keep")
    assert default > 20 * 8 * 100  # glibc returns the freed blocks: they fault in on every frame
    assert kept < 100
