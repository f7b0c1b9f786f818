"""The devkit's figures and text files from integer counts.

The devkit keeps counts in ``float`` and adds them over frames in that order, then prints
``err / max(px, 1)`` (float32 division) with ``"%f "`` — six decimals, a trailing space — for
bg, bg_est, fg, fg_est, all, all_est and density (= px_all_est / px_all). Sums above 2^24 round in
float32, so the pooling below replays that arithmetic exactly rather than summing integers.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

STATS_COLUMNS = ("bg", "bg_est", "fg", "fg_est", "all", "all_est", "density")


def pool_float32(counts: Iterable[Sequence[int]]) -> np.ndarray:
    """Add per-frame count vectors in float32, in the given (frame) order, as the devkit does."""
    total = None
    for row in counts:
        row32 = np.asarray(row, dtype=np.float32)  # exact: per-frame counts are far below 2^24
        total = row32.copy() if total is None else (total + row32).astype(np.float32)
    if total is None:
        raise ValueError("no frames to pool")
    return total


def stats_from_counts(counts: Sequence[float]) -> np.ndarray:
    """The seven float32 figures of a stats line from 12 (float32) counts."""
    c = np.asarray(counts, dtype=np.float32)
    one = np.float32(1.0)
    figures = [c[i] / max(c[i + 1], one) for i in range(0, 12, 2)]
    figures.append(c[11] / max(c[9], one))
    return np.array(figures, dtype=np.float32)


def format_figures(figures: Sequence[float]) -> str:
    """``"%f "`` for each figure, as the devkit prints them (float32 promoted to double)."""
    # printf-style on purpose: this must match C's "%f" byte for byte.
    return "".join("%f " % float(value) for value in np.asarray(figures, dtype=np.float32))  # noqa: UP031


def stats_file_text(per_frame_counts: Iterable[Sequence[int]]) -> str:
    """Contents of ``stats_<benchmark>.txt``: the pooled line, newline-terminated."""
    return format_figures(stats_from_counts(pool_float32(per_frame_counts))) + "\n"


def error_file_text(frame_counts: Sequence[int]) -> str:
    """Contents of ``errors_<benchmark>/<id>_10.txt`` (no trailing newline, as the devkit writes it)."""
    return format_figures(stats_from_counts(np.asarray(frame_counts, dtype=np.float32)))
