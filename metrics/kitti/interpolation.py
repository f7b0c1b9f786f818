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

    The left / right valid neighbour of a query pixel is found by binary search in the sorted flat
    indices of the valid pixels, so the cost grows with the number of query pixels, not the image.
    """

    def __init__(self, valid: np.ndarray) -> None:
        if valid.ndim != 2:
            raise ValueError(f"valid must be H x W, got shape {valid.shape}")
        self.valid = valid
        self._planned = False

    def _plan(self) -> None:
        # Deferred: a dense prediction never needs it.
        self._planned = True
        height, width = self.valid.shape
        row_has_valid = self.valid.any(axis=1)
        nonempty = np.flatnonzero(row_has_valid)
        self.empty = nonempty.size == 0
        if self.empty:
            return
        # Step 2: rows above the first / below the last non-empty row take that row.
        self.src_row = np.clip(np.arange(height), nonempty[0], nonempty[-1])
        self.row_filled = row_has_valid[self.src_row]
        self.valid_index = np.flatnonzero(self.valid)

    def at(self, values: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filled values and validity at pixels ``(rows[i], cols[i])`` (see :meth:`at_flat`)."""
        return self.at_flat(values, np.asarray(rows) * self.valid.shape[1] + np.asarray(cols))

    def at_flat(self, values: np.ndarray, flat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Filled values and validity at flat pixel indices ``flat`` (``row * W + col``).

        Args:
            values: H x W or H x W x C map (same size as the mask).
            flat: integer indices of the query pixels.

        Returns:
            (N or N x C values, N bool): the value after ``interpolateBackground`` and whether the
            pixel is valid after it. Pixels that stay invalid keep the input value.
        """
        if values.shape[:2] != self.valid.shape:
            raise ValueError(f"values {values.shape} and valid {self.valid.shape} differ in size")
        flat_values = values.reshape(self.valid.size, -1)
        out = np.take(flat_values, flat, axis=0)  # row gathers: np.take is ~4x faster than indexing
        if not self._planned:
            self._plan()
        if self.empty:
            return out.reshape(flat.shape + values.shape[2:]), np.zeros(flat.shape, dtype=bool)
        width = self.valid.shape[1]
        rows = flat // width
        filled = self.row_filled[rows]
        r = self.src_row[rows[filled]]
        query = flat[filled] + (r - rows[filled]) * width  # the same column in the source row
        vi = self.valid_index
        pos = np.searchsorted(vi, query)  # vi[pos - 1] < query <= vi[pos]
        is_valid = (pos < vi.size) & (vi[np.minimum(pos, vi.size - 1)] == query)
        left = vi[np.maximum(pos - 1, 0)]
        right = vi[np.minimum(pos + is_valid, vi.size - 1)]
        row_start = r * width
        has_left = (pos > 0) & (left >= row_start)
        has_right = (pos + is_valid < vi.size) & (right < row_start + width)
        left_value = np.take(flat_values, left, axis=0)
        right_value = np.take(flat_values, right, axis=0)
        fill = np.where(
            (has_left & has_right)[:, None],
            np.minimum(left_value, right_value),
            np.where((has_left & ~has_right)[:, None], left_value, right_value),
        )
        fill[is_valid] = flat_values[query[is_valid]]
        out[filled] = fill
        return out.reshape(flat.shape + values.shape[2:]), filled


def interpolate_background(values: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The whole map after ``interpolateBackground``: (filled values, valid after filling)."""
    height, width = valid.shape
    rows, cols = np.divmod(np.arange(height * width), width)
    filled, filled_valid = BackgroundFill(valid).at(values, rows, cols)
    return filled.reshape(values.shape), filled_valid.reshape(height, width)
