"""Pinning the number of compute threads (OpenMP/MKL, torch, onnxruntime) and the CPU affinity."""

from __future__ import annotations

import os
import sys


def pin_threads(threads: int) -> dict:
    """Limit every thread pool we use to ``threads`` and bind the process to that many CPUs.

    Environment variables only take effect in libraries not yet loaded, so call this early.
    Returns what was set, for provenance.
    """
    if threads < 1:
        raise ValueError("threads must be >= 1")
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
        os.environ[var] = str(threads)
    affinity = None
    if hasattr(os, "sched_setaffinity"):
        cpus = sorted(os.sched_getaffinity(0))
        if len(cpus) > threads:
            os.sched_setaffinity(0, cpus[:threads])
        affinity = sorted(os.sched_getaffinity(0))
    if "torch" in sys.modules:
        import torch

        torch.set_num_threads(threads)
    return {"threads": threads, "cpu_affinity": affinity}
