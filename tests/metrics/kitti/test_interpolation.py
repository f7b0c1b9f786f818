"""``interpolateBackground`` on hand-made patterns and against a direct transcription of its rules."""

from __future__ import annotations

import numpy as np
import pytest
from monosf.metrics.kitti.interpolation import BackgroundFill, interpolate_background

NAN = np.nan


def _fill(rows):
    values = np.array(rows, dtype=np.float32)
    valid = np.isfinite(values)
    filled, filled_valid = interpolate_background(np.nan_to_num(values), valid)
    return np.where(filled_valid, filled, np.nan)


def test_row_holes_take_min_of_neighbours_and_ends_copy():
    out = _fill([[NAN, 5, NAN, NAN, 3, NAN, 7, NAN]])
    np.testing.assert_array_equal(out, [[5, 5, 3, 3, 3, 3, 7, 7]])


def test_columns_only_extrapolate_top_and_bottom():
    out = _fill(
        [
            [NAN, NAN, NAN],
            [1, NAN, 2],
            [NAN, NAN, NAN],  # interior empty row: stays invalid
            [4, NAN, NAN],
            [NAN, NAN, NAN],
        ]
    )
    expected = [[1, 1, 2], [1, 1, 2], [NAN, NAN, NAN], [4, 4, 4], [4, 4, 4]]
    np.testing.assert_array_equal(out, expected)


def test_all_invalid_map_stays_invalid():
    out = _fill([[NAN, NAN], [NAN, NAN]])
    assert np.isnan(out).all()


def test_flow_components_take_their_own_min():
    values = np.zeros((1, 3, 2), dtype=np.float32)
    values[0, 0] = (1, 9)
    values[0, 2] = (5, 2)
    valid = np.array([[True, False, True]])
    filled, filled_valid = interpolate_background(values, valid)
    assert filled_valid.all()
    np.testing.assert_array_equal(filled[0, 1], [1, 2])


def _reference(values: np.ndarray, valid: np.ndarray):
    """The devkit's loops, transcribed literally (slow; for comparison only)."""
    v = values.copy()
    ok = valid.copy()
    height, width = ok.shape
    for r in range(height):
        count = 0
        for c in range(width):
            if ok[r, c]:
                if count >= 1:
                    u1, u2 = c - count, c - 1
                    if u1 > 0 and u2 < width - 1:
                        v[r, u1 : u2 + 1] = min(v[r, u1 - 1], v[r, u2 + 1])
                        ok[r, u1 : u2 + 1] = True
                count = 0
            else:
                count += 1
        for c in range(width):
            if ok[r, c]:
                v[r, :c] = v[r, c]
                ok[r, :c] = True
                break
        for c in range(width - 1, -1, -1):
            if ok[r, c]:
                v[r, c + 1 :] = v[r, c]
                ok[r, c + 1 :] = True
                break
    for c in range(width):
        for r in range(height):
            if ok[r, c]:
                v[:r, c] = v[r, c]
                ok[:r, c] = True
                break
        for r in range(height - 1, -1, -1):
            if ok[r, c]:
                v[r + 1 :, c] = v[r, c]
                ok[r + 1 :, c] = True
                break
    return v, ok


@pytest.mark.parametrize("seed", range(6))
def test_matches_literal_transcription_on_random_masks(seed):
    rng = np.random.default_rng(seed)
    height, width = rng.integers(1, 12), rng.integers(1, 15)
    values = rng.uniform(0, 50, (height, width)).astype(np.float32)
    valid = rng.random((height, width)) < rng.uniform(0.05, 0.9)
    valid[rng.random(height) < 0.3] = False  # some empty rows
    expected, expected_ok = _reference(values, valid)
    filled, filled_ok = interpolate_background(values, valid)
    np.testing.assert_array_equal(filled_ok, expected_ok)
    np.testing.assert_array_equal(filled[filled_ok], expected[expected_ok])


def test_query_subset_equals_full_map():
    rng = np.random.default_rng(7)
    values = rng.uniform(0, 9, (8, 10)).astype(np.float32)
    valid = rng.random((8, 10)) < 0.4
    full, full_ok = interpolate_background(values, valid)
    rows, cols = np.array([0, 3, 7, 5]), np.array([9, 0, 4, 5])
    sub, sub_ok = BackgroundFill(valid).at(values, rows, cols)
    np.testing.assert_array_equal(sub_ok, full_ok[rows, cols])
    np.testing.assert_array_equal(sub[sub_ok], full[rows, cols][sub_ok])
