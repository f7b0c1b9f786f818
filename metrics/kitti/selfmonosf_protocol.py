"""How Self-Mono-SF's own evaluation (``Eval_SceneFlow_KITTI_Train``) computed the paper's KITTI numbers.

Differences from the devkit: occ GT only; no hole filling (its predictions are dense; a missing pixel
of a PNG reads as 0); float32 thresholds, so exact ties are inliers; the flow ratio divides by
``||f_gt|| + 1e-8``; and per image the outlier count is divided by a fixed constant — the mean number
of GT pixels per image over the 200 KITTI training frames, 91875.68 for D1, D2 and Fl, 91873.4 for
SF — and these per-image values are averaged over images. That equals pixel pooling only on the full
200-frame set.

Per-frame counts are ``[outliers, gt_pixels]`` per metric, so shards still add exactly.
"""

from __future__ import annotations

import numpy as np
from monosf.metrics.kitti.frame_data import FrameGroundTruth, FramePrediction
from monosf.metrics.kitti.outliers import disparity_outliers, flow_outliers

PIXELS_PER_IMAGE = {"D1": 91875.68, "D2": 91875.68, "Fl": 91875.68, "SF": 91873.4}
_GT = {"D1": "disp_occ_0", "D2": "disp_occ_1", "Fl": "flow_occ"}
_PRED = {"D1": "disp_0", "D2": "disp_1", "Fl": "flow"}


def metrics_for(pred_folders) -> list[str]:
    present = set(pred_folders)
    out = [m for m in ("D1", "D2", "Fl") if _PRED[m] in present]
    return out + (["SF"] if len(out) == 3 else [])


def score_frame(gt: FrameGroundTruth, pred: FramePrediction) -> dict[str, np.ndarray]:
    """``{metric: [outliers, gt_pixels]}`` for one frame."""
    size = gt.shape[0] * gt.shape[1]
    counts = {}
    all_valid = np.ones(size, dtype=bool)
    any_outlier = np.zeros(size, dtype=bool)
    for metric in metrics_for([f for f in _PRED.values() if getattr(pred, f) is not None]):
        if metric == "SF":
            continue
        sparse = gt.maps[_GT[metric]]
        prediction = getattr(pred, _PRED[metric])
        est = prediction.decode(prediction.raw.reshape(prediction.valid.size, -1)[sparse.index])
        est[~prediction.valid.reshape(-1)[sparse.index]] = 0.0  # a missing pixel reads as 0
        if metric == "Fl":
            outlier = flow_outliers(sparse.values, est, tie_is_outlier=False, magnitude_eps=1e-8)
        else:
            outlier = disparity_outliers(sparse.values, est[:, 0], tie_is_outlier=False)
        counts[metric] = np.array([np.count_nonzero(outlier), outlier.size], dtype=np.int64)
        valid = np.zeros(size, dtype=bool)
        valid[sparse.index] = True
        all_valid &= valid
        any_outlier[sparse.index[outlier]] = True
    if len(counts) == 3:
        counts["SF"] = np.array(
            [np.count_nonzero(any_outlier & all_valid), np.count_nonzero(all_valid)], dtype=np.int64
        )
    return counts


def figures(per_frame: dict[str, np.ndarray]) -> dict[str, float]:
    """Percent per metric: mean over images of ``outliers / PIXELS_PER_IMAGE[metric]`` x 100."""
    return {
        metric: float(np.mean(counts[:, 0] / PIXELS_PER_IMAGE[metric]) * 100.0)
        for metric, counts in per_frame.items()
    }
