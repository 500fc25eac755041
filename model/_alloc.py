"""The C allocator's settings for the model's arrays (glibc).

An evaluation makes many temporary arrays of 0.1 to 15 MB: first-layer fields, shares, random
draws, envelopes. By default glibc maps arrays above its mmap threshold afresh, and gives the
freed memory at the top of its heap back to the system above its trim threshold, so such arrays
keep arriving as new pages. On this project's virtual machines the first touch of a page costs
3 to 8 us, 1 to 2 ms per MB: a 4.4 MB array costs 4 to 9 ms to allocate and fill afresh against
0.2 ms reused. That was a quarter of a point with 16 fluctuation samples
(benchmarks/bench_point.py).

:func:`keep_freed_memory` raises both thresholds, so that the process reuses the memory it has
freed. Its resident size then stays at its peak, at most a few hundred MB for the model. A
``MALLOC_MMAP_THRESHOLD_`` in the environment is the user's choice and is left alone. Dask's
nanny sets ``MALLOC_TRIM_THRESHOLD_`` = 64 KiB in its workers, which makes this worse
(sweeps/cluster.py), so that one is overridden.
"""

from __future__ import annotations

import ctypes
import os
import sys

#: mallopt parameters (glibc's malloc.h)
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: glibc's largest mmap threshold on 64-bit systems (HEAP_MAX_SIZE / 2)
MMAP_THRESHOLD = 32 * 2**20
TRIM_THRESHOLD = 2**30


def keep_freed_memory() -> bool:
    """Serve arrays up to 32 MiB from the heap and keep up to 1 GiB of freed memory in the
    process (glibc's mallopt). Returns whether the settings were made: False where the C
    library is not glibc, or when ``MALLOC_MMAP_THRESHOLD_`` is set."""
    if not sys.platform.startswith("linux") or "MALLOC_MMAP_THRESHOLD_" in os.environ:
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the C library of this process
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    mmap = mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)
    trim = mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD)
    return bool(mmap and trim)
