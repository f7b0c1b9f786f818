"""Images a reader looks at beside the numbers: the devkit's error images and colour-coded maps.

Error images follow the devkit's log colour coding: at every GT pixel (occ) the normalised error
``min(err / 3, 20 * err / |gt|)`` selects one of ten colours (blue = small, red = large; the outlier
threshold is at 1), pixels without noc GT are drawn at half intensity, and each pixel is painted as a
3 x 3 block (in scan order, later pixels overwrite earlier ones), skipping the image border.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

# (lower bound, upper bound, R, G, B) of the devkit's log colour table.
LOG_COLORS = np.array(
    [
        [0, 0.0625, 49, 54, 149],
        [0.0625, 0.125, 69, 117, 180],
        [0.125, 0.25, 116, 173, 209],
        [0.25, 0.5, 171, 217, 233],
        [0.5, 1, 224, 243, 248],
        [1, 2, 254, 224, 144],
        [2, 4, 253, 174, 97],
        [4, 8, 244, 109, 67],
        [8, 16, 215, 48, 39],
        [16, 1e9, 165, 0, 38],
    ]
)


def _log_colour(n_err: np.ndarray) -> np.ndarray:
    rgb = np.zeros(n_err.shape + (3,), dtype=np.uint8)
    for low, high, r, g, b in LOG_COLORS:
        rgb[(n_err >= low) & (n_err < high)] = (r, g, b)
    return rgb


def _paint_blocks(colours: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """3 x 3 blocks around interior ``mask`` pixels; where blocks overlap, the later pixel in scan order wins."""
    height, width = mask.shape
    image = np.zeros((height, width, 3), dtype=np.uint8)
    inner = np.zeros_like(mask)
    inner[1:-1, 1:-1] = mask[1:-1, 1:-1]
    # Lowest priority first: a source at (y + dy, x + dx) with larger (dy, dx) is painted later.
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            src = np.zeros_like(inner)
            dst = np.zeros((height, width, 3), dtype=np.uint8)
            ys, xs = np.nonzero(inner)
            ty, tx = ys - dy, xs - dx
            # The target (ty, tx) is painted by source (ys, xs) whose offset to it is (dy, dx).
            src[ty, tx] = True
            dst[ty, tx] = colours[ys, xs]
            image[src] = dst[src]
    return image


def disparity_error_image(d_est: np.ndarray, gt_noc: np.ndarray, gt_occ: np.ndarray) -> np.ndarray:
    """RGB error image of a (hole-filled) disparity map; GT maps use 0 / NaN for invalid."""
    valid_occ = np.isfinite(gt_occ) & (gt_occ > 0)
    valid_noc = np.isfinite(gt_noc) & (gt_noc > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        err = np.abs(d_est.astype(np.float32) - gt_occ.astype(np.float32))
        n_err = np.minimum(err / 3.0, 20.0 * err / np.abs(gt_occ))
    colours = _log_colour(np.where(valid_occ, n_err, 0))
    colours[valid_occ & ~valid_noc] //= 2
    return _paint_blocks(colours, valid_occ)


def flow_error_image(
    f_est: np.ndarray, gt_noc: np.ndarray, valid_noc: np.ndarray, gt_occ: np.ndarray, valid_occ: np.ndarray
) -> np.ndarray:
    """RGB error image of a (hole-filled) flow map (H x W x 2)."""
    d = f_est.astype(np.float32) - gt_occ.astype(np.float32)
    err = np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2)
    mag = np.sqrt(gt_occ[..., 0] ** 2 + gt_occ[..., 1] ** 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        n_err = np.minimum(err / 3.0, 20.0 * err / mag)
    colours = _log_colour(np.where(valid_occ, n_err, 0))
    colours[valid_occ & ~valid_noc] //= 2
    return _paint_blocks(colours, valid_occ)


# The devkit's disparity false-colour map: (R, G, B, weight) control points.
_DISP_MAP = np.array(
    [
        [0, 0, 0, 114],
        [0, 0, 1, 185],
        [1, 0, 0, 114],
        [1, 0, 1, 174],
        [0, 1, 0, 114],
        [0, 1, 1, 185],
        [1, 1, 0, 114],
        [1, 1, 1, 0],
    ],
    dtype=np.float64,
)


def disparity_colour(disp: np.ndarray, max_disp: float | None = None) -> np.ndarray:
    """False-colour RGB image of a disparity map (black = far / invalid, white = near)."""
    disp = np.nan_to_num(disp.astype(np.float64), nan=0.0)
    max_disp = float(max_disp or max(disp.max(), 1.0))
    weights = _DISP_MAP[:-1, 3]
    cumsum = np.concatenate([[0.0], np.cumsum(weights / weights.sum())])
    value = np.clip(disp / max_disp, 0.0, 1.0)
    index = np.clip(np.searchsorted(cumsum, value, side="right") - 1, 0, 6)
    w = 1.0 - (value - cumsum[index]) * (weights.sum() / weights[index])
    rgb = w[..., None] * _DISP_MAP[index, :3] + (1.0 - w[..., None]) * _DISP_MAP[index + 1, :3]
    return (rgb * 255.0).astype(np.uint8)


def flow_colour(flow: np.ndarray, max_flow: float | None = None) -> np.ndarray:
    """RGB image of a flow map: hue = direction, saturation = magnitude / max_flow; invalid (NaN) black."""
    valid = np.isfinite(flow).all(axis=2)
    f = np.where(valid[..., None], flow, 0.0)
    mag = np.sqrt(f[..., 0] ** 2 + f[..., 1] ** 2)
    max_flow = float(max_flow or max(mag.max(), 1.0))
    hue = (np.degrees(np.arctan2(f[..., 1], f[..., 0])) % 360.0) / 2.0  # OpenCV hue is 0..180
    hsv = np.stack([hue, np.clip(mag / max_flow, 0, 1) * 255.0, np.full(mag.shape, 255.0)], axis=2).astype(
        np.uint8
    )
    rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)
    rgb[~valid] = 0
    return rgb


def write_rgb(path: str | os.PathLike, rgb: np.ndarray) -> None:
    os.makedirs(os.path.dirname(path), exist_ok=True)
    ok, buffer = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise OSError(f"{path}: PNG encoding failed")
    buffer.tofile(path)
