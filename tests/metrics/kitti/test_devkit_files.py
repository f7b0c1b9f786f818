"""Pooling in float32 and the devkit's number format."""

from __future__ import annotations

import numpy as np
from monosf.metrics.kitti.devkit_files import (
    error_file_text,
    pool_float32,
    stats_file_text,
    stats_from_counts,
)


def test_float32_accumulation_past_2_pow_24_loses_what_the_devkit_loses():
    big = [0] * 12
    big[9] = 2**24  # px_all of a first "frame"
    one = [0] * 12
    one[9] = 1
    pooled = pool_float32([big] + [one] * 10)
    assert pooled[9] == np.float32(2**24)  # each +1 rounds away in float32
    assert sum(row[9] for row in [big] + [one] * 10) == 2**24 + 10  # the integers do not


def test_pooling_follows_frame_order():
    a = [0] * 12
    a[9] = 2**24
    b = [0] * 12
    b[9] = 1
    forward = pool_float32([a, b, b])[9]
    backward = pool_float32([b, b, a])[9]
    assert forward == np.float32(2**24) and backward == np.float32(2**24 + 2)


def test_stats_line_format_and_density():
    counts = [1, 4, 0, 0, 2, 8, 1, 2, 3, 12, 1, 2]
    figures = stats_from_counts(counts)
    np.testing.assert_allclose(figures, [0.25, 0.0, 0.25, 0.5, 0.25, 0.5, 2 / 12], rtol=1e-7)
    assert stats_file_text([counts]) == "0.250000 0.000000 0.250000 0.500000 0.250000 0.500000 0.166667 \n"
    assert error_file_text(counts) == "0.250000 0.000000 0.250000 0.500000 0.250000 0.500000 0.166667 "


def test_zero_pixels_divide_by_one():
    assert stats_file_text([[0] * 12]) == "0.000000 " * 7 + "\n"
