"""The two bilinear resize rules depth protocols use to bring a prediction to the GT size.

``align-corners`` (PyTorch ``F.interpolate(mode="bilinear", align_corners=True)``, Self-Mono-SF): output
pixel (i, j) of an (H_out, W_out) map samples the input (H_in, W_in) at

    y = i · (H_in − 1) / (H_out − 1)   (y = 0 when H_out = 1),   x likewise,
    y0 = floor(y), y1 = min(y0 + 1, H_in − 1), wy = y − y0          (x0, x1, wx likewise)
    out = (1 − wy) · ((1 − wx) · a[y0, x0] + wx · a[y0, x1]) + wy · ((1 − wx) · a[y1, x0] + wx · a[y1, x1])

so the corner pixels of input and output coincide. As in PyTorch's CPU kernel, the scale, the source
coordinates y, x and the weights wy, wx are float32 (so sampling positions match it bit for bit); the
interpolation itself is evaluated in float64.

``cv2-linear`` (OpenCV ``cv2.resize`` with its default ``INTER_LINEAR``, monodepth2): half-pixel centres,
``x = (j + 0.5) · W_in / W_out − 0.5`` clamped to the border; OpenCV does the arithmetic.
"""

from __future__ import annotations

import cv2
import numpy as np
from monosf.metrics.errors import InputError


def _check(array: np.ndarray, height: int, width: int) -> None:
    if array.ndim != 2 or array.shape[0] < 1 or array.shape[1] < 1:
        raise InputError(f"resize: expected a non-empty H x W array, got shape {array.shape}")
    if height < 1 or width < 1:
        raise InputError(f"resize: output size {height} x {width} must be positive")


def _axis(n_in: int, n_out: int, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i0, i1, w) of the align-corners sampling along one axis for output ``positions``."""
    scale = np.float32(n_in - 1) / np.float32(n_out - 1) if n_out > 1 else np.float32(0)
    source = positions.astype(np.float32) * scale
    i0 = np.minimum(np.floor(source).astype(np.int64), n_in - 1)
    i1 = np.minimum(i0 + 1, n_in - 1)
    weight = (source - i0.astype(np.float32)).astype(np.float64)
    return i0, i1, weight


def sample_align_corners(
    array: np.ndarray, out_size: tuple[int, int], rows: np.ndarray, cols: np.ndarray
) -> np.ndarray:
    """The align-corners resize of ``array`` to ``out_size`` = (H, W), evaluated only at (``rows``, ``cols``)."""
    height, width = out_size
    _check(array, height, width)
    a = np.asarray(array, dtype=np.float64)
    y0, y1, wy = _axis(a.shape[0], height, np.asarray(rows))
    x0, x1, wx = _axis(a.shape[1], width, np.asarray(cols))
    top = (1 - wx) * a[y0, x0] + wx * a[y0, x1]
    bottom = (1 - wx) * a[y1, x0] + wx * a[y1, x1]
    return (1 - wy) * top + wy * bottom


def resize_align_corners(array: np.ndarray, height: int, width: int) -> np.ndarray:
    """The whole align-corners bilinear resize of an H x W ``array`` to ``height`` x ``width`` (float64)."""
    rows, cols = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    return sample_align_corners(array, (height, width), rows, cols)


def resize_cv2_linear(array: np.ndarray, height: int, width: int) -> np.ndarray:
    """``cv2.resize(array, (width, height))`` (INTER_LINEAR) on float32, as monodepth2 resizes disparities."""
    _check(array, height, width)
    return cv2.resize(np.asarray(array, dtype=np.float32), (width, height), interpolation=cv2.INTER_LINEAR)
