"""Keep freed memory in the process instead of handing it back to the system (glibc).

A CPU step allocates and frees tens of video-sized buffers (``24 × 4 × 256²`` floats,
19–25 MB each). glibc's ``malloc`` serves such blocks with ``mmap`` and returns them on
``free``, or trims them off the heap's top, so every step pays for the same memory
again as page faults: about 70 000 minor faults a step at 24 frames of 256², 15–25 %
of its CPU time. :func:`retain_freed_memory` raises glibc's mmap and trim thresholds
(``mallopt``), so freed blocks are reused by the next allocation. The cost is that the
process keeps its peak heap while it runs; nothing changes in the results.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import sys

log = logging.getLogger(__name__)

#: ``mallopt`` parameter numbers of glibc's ``<malloc.h>``.
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
#: Largest mmap threshold glibc accepts on 64-bit (``HEAP_MAX_SIZE / 2``): blocks above
#: it keep being mapped (and faulted in) each time.
MAX_MMAP_THRESHOLD = 32 * 1024 * 1024
#: Heap top kept when memory is freed (bytes): far above one step's working set.
TRIM_THRESHOLD = 1 << 31


def retain_freed_memory() -> bool:
    """Ask glibc to reuse freed memory rather than map and fault it in again; calling it again is harmless.

    Returns
    -------
    bool
        True if the thresholds are set (Linux with glibc), False elsewhere (no-op).
    """
    if not sys.platform.startswith("linux"):
        return False
    name = ctypes.util.find_library("c") or "libc.so.6"
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl and other C libraries have no mallopt
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    ok = bool(mallopt(M_MMAP_THRESHOLD, MAX_MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    log.debug("glibc mallopt thresholds set: %s", ok)
    return ok
