"""The devkit's ``interpolateBackground``: how KITTI fills the holes of a sparse prediction.

1. Rows: a run of invalid pixels between two valid ones takes ``min(left, right)``; invalid pixels
   before the first valid one copy it, those after the last valid one copy that. Rows with no valid
   pixel are left alone.
2. Columns: only extrapolation to the top and bottom (copy the first / last valid value). After step 1
   a row is either full or empty, so this copies the first non-empty row upwards and the last one
   downwards; empty rows *between* non-empty ones stay invalid.

Multi-channel maps (flow) fill each channel independently with its own ``min``.
The scorer only needs filled values at ground-truth pixels, so the core function answers for a set of
pixels without building the filled map.
"""

from __future__ import annotations

import numpy as np


class BackgroundFill:
    """The hole-filling plan of one validity mask, answering for any set of pixels.

    Built once per prediction map (O(H x W)); :meth:`at` then costs O(number of query pixels).
    """

    def __init__(self, valid: np.ndarray) -> None:
        if valid.ndim != 2:
            raise ValueError(f"valid must be H x W, got shape {valid.shape}")
        self.valid = valid
        height, width = valid.shape
        self.width = width
        row_has_valid = valid.any(axis=1)
        nonempty = np.flatnonzero(row_has_valid)
        self.empty = nonempty.size == 0
        if self.empty:
            return
        first, last = nonempty[0], nonempty[-1]
        rows = np.arange(height)
        # Step 2: rows above the first / below the last non-empty row take that row.
        self.src_row = np.clip(rows, first, last)
        self.row_filled = row_has_valid[self.src_row]
        col_index = np.arange(width, dtype=np.int32)
        self.left = np.maximum.accumulate(np.where(valid, col_index, -1), axis=1)
        self.right = np.minimum.accumulate(np.where(valid, col_index, width)[:, ::-1], axis=1)[:, ::-1]

    def at(self, values: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filled values and validity at pixels ``(rows[i], cols[i])``.

        Args:
            values: H x W or H x W x C map (same size as the mask).
            rows, cols: integer pixel coordinates of the query pixels.

        Returns:
            (N or N x C values, N bool): the value after ``interpolateBackground`` and whether the
            pixel is valid after it. Pixels that stay invalid keep the input value.
        """
        if values.shape[:2] != self.valid.shape:
            raise ValueError(f"values {values.shape} and valid {self.valid.shape} differ in size")
        out = values[rows, cols]
        if self.empty:
            return out, np.zeros(rows.shape, dtype=bool)
        filled = self.row_filled[rows]
        r = self.src_row[rows[filled]]
        c = cols[filled]
        left = self.left[r, c]
        right = self.right[r, c]
        has_left = left >= 0
        has_right = right < self.width
        left_value = values[r, np.maximum(left, 0)]
        right_value = values[r, np.minimum(right, self.width - 1)]
        shape = (-1,) + (1,) * (values.ndim - 2)
        both = (has_left & has_right).reshape(shape)
        only_left = (has_left & ~has_right).reshape(shape)
        # A pixel that is itself valid has left == right == its own column, so min() returns its value.
        out[filled] = np.where(
            both, np.minimum(left_value, right_value), np.where(only_left, left_value, right_value)
        )
        return out, filled


def interpolate_background(values: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The whole map after ``interpolateBackground``: (filled values, valid after filling)."""
    height, width = valid.shape
    rows, cols = np.divmod(np.arange(height * width), width)
    filled, filled_valid = BackgroundFill(valid).at(values, rows, cols)
    return filled.reshape(values.shape), filled_valid.reshape(height, width)
