"""Keep the memory a frame's temporaries freed mapped, for the next frame (glibc).

glibc's malloc gives a block above its mmap threshold (128 KiB at first, raised as larger
blocks are freed) a mapping of its own and returns the free top of the heap to the kernel
beyond its trim threshold (a thread's own arena: at once, with `madvise`). A frame's
arrays then fault their pages in afresh on every frame:
- the tracker's (depth and mask crops, the z-buffer, index arrays: 0.1 to 1 MB each):
  150 to 360 minor page faults a frame at 848x480, about 1 ms of its 5 on one core;
- the log writer's thread (the images' copies, the PNG, the chunk and its compressed
  bytes, about 1 MB each): rewriting a 199-frame 848x480 log of the synthetic cell
  (`cell/joblog/convert.py`) took 9.4 to 10.4 ms of that thread's CPU a frame with
  glibc's defaults, 6.9 to 7.5 ms with the thresholds below (three runs each, interleaved).
Fixed thresholds keep such blocks in the heap and the heap's top mapped; the process holds
on to up to TRIM_THRESHOLD_B of free heap instead. The tracker and the log writer set
them (whichever comes first); a setting the user made (`MALLOC_MMAP_THRESHOLD_`,
`MALLOC_TRIM_THRESHOLD_`) is overridden.
"""

from __future__ import annotations

import ctypes
import functools

#: mallopt's parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: blocks below this come from the heap: a frame's arrays, a 1280x720 colour image included;
#: larger ones keep a mapping of their own, returned when freed
MMAP_THRESHOLD_B = 4 << 20
#: free memory at the top of the heap is kept mapped up to this: more than a frame's
#: temporaries at 1280x720
TRIM_THRESHOLD_B = 32 << 20


@functools.cache
def keep_freed_memory() -> bool:
    """Set glibc's thresholds, once per process; False where the C library has no mallopt
    (not glibc) or refuses them."""
    return _mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_B) and _mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_B)


def _mallopt(param: int, value: int) -> bool:
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the C library the interpreter runs on
    except (OSError, AttributeError):
        return False
    return bool(mallopt(ctypes.c_int(param), ctypes.c_int(value)))
