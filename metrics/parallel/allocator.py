"""Keeping freed memory in the process (glibc ``mallopt``), so tensors of repeated forwards reuse warm pages.

By default glibc serves allocations above a dynamic threshold (at most 32 MiB) with fresh ``mmap`` pages and
returns freed heap tops to the kernel. A model forward at 256 x 832 allocates and frees many 5-40 MB tensors,
and scoring a frame many 0.1-8 MB arrays (decoded PNGs, cache entries), so every repetition would page-fault
its working set back in (measured: a 38 MB concatenation costs 17-20 ms that way, 4-7 ms on reused memory;
scoring workers spent 14 % of their time in the kernel, 4 % with this). ``M_MMAP_MAX = 0`` serves every
allocation from the heap and a large ``M_TRIM_THRESHOLD`` keeps freed memory there; the process's resident memory then stays at its peak.

This is process-wide. It is a no-op where glibc is not the C library.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

_M_TRIM_THRESHOLD = -1
_M_MMAP_MAX = -4
_TRIM_THRESHOLD_BYTES = 2**31 - 1  # the largest int mallopt takes: never trim the heap top

_applied: dict | None = None


def keep_freed_memory() -> dict:
    """Apply the two ``mallopt`` settings once per process; returns what was set (for provenance)."""
    global _applied
    if _applied is not None:
        return _applied
    result = {"mallopt": False, "reason": "not glibc"}
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            mallopt = libc.mallopt
        except (OSError, AttributeError):
            mallopt = None
        if mallopt is not None:
            mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
            ok = bool(mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_BYTES))
            ok = bool(mallopt(_M_MMAP_MAX, 0)) and ok
            result = {"mallopt": ok, "M_MMAP_MAX": 0, "M_TRIM_THRESHOLD": _TRIM_THRESHOLD_BYTES}
    _applied = result
    return result
