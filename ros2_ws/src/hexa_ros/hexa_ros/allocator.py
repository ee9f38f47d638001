"""glibc malloc settings for the processes hexa starts (the CLI, every node, sweep workers).

numpy allocates each temporary with malloc. glibc serves blocks above its mmap threshold
(128 KiB, adapting upwards) with fresh mappings, and gives the top of the heap back to the
kernel once more than its trim threshold is free; either way the next array of a few hundred
kilobytes starts on untouched pages. A simulation of a few thousand ticks takes ~800 page faults
per run that way (measured: `hexa sim` on the paper line, 9 % of its time). Raising both
thresholds keeps freed memory for the next temporary; the process holds at most
TRIM_THRESHOLD_BYTES of free heap more than before.

Only entry points call ``tune_allocator``; importing hexa's modules changes nothing. Not glibc
(musl, macOS): a no-op that returns False.
"""
from __future__ import annotations

import ctypes
import sys

#: mallopt parameters (glibc malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Blocks up to this come from the heap (glibc's own upper limit for its adaptive threshold).
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
#: Free heap kept for reuse before it is returned to the kernel.
TRIM_THRESHOLD_BYTES = 128 * 1024 * 1024

_tuned = False


def tune_allocator() -> bool:
    """Apply the thresholds once per process; True when glibc accepted them."""
    global _tuned
    if _tuned:
        return True
    if not sys.platform.startswith('linux'):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    # glibc returns 1 on success; musl's mallopt is a stub returning 0
    _tuned = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES))
    return _tuned
