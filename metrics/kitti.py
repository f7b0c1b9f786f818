"""KITTI 2015 scene-flow scoring, exactly as the official devkit (``evaluate_scene_flow.cpp``) does it.

Per frame and benchmark the result is 12 **integer counts** (:data:`COUNT_FIELDS`): outliers and pixels
for background (obj_map == 0), foreground and all GT pixels, each over the hole-filled prediction and
over the pixels the prediction originally had ("est"). Integer counts add exactly, so shards and frame
subsets combine without loss; the devkit's published figures pool them over frames in float32, in
frame order (see :mod:`metrics.devkit_files`).

Benchmarks (devkit names): ``disp_{noc,occ}_0`` (D1: ``disp_0`` vs ``disp_*_0``), ``disp_{noc,occ}_1``
(D2: ``disp_1`` vs ``disp_*_1``), ``flow_{noc,occ}`` (Fl), ``scene_flow_{noc,occ}`` (SF: a pixel counts
where all three GT maps are valid and is an outlier if any of D1, D2, Fl is; its "est" subset and
density follow ``disp_0``'s validity). A benchmark runs only when its prediction folders exist.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from metrics.frame_data import FrameGroundTruth, FramePrediction, PredictionMap
from metrics.interpolation import BackgroundFill
from metrics.outliers import disparity_outliers, flow_outliers

COUNT_FIELDS = (
    "err_bg", "px_bg", "err_bg_est", "px_bg_est",
    "err_fg", "px_fg", "err_fg_est", "px_fg_est",
    "err_all", "px_all", "err_all_est", "px_all_est",
)  # fmt: skip


@dataclass(frozen=True)
class Benchmark:
    name: str  # devkit name, used for stats_<name>.txt
    metric: str  # "D1", "D2", "Fl" or "SF"
    gt: str  # "noc" or "occ"
    pred_folders: tuple[str, ...]


BENCHMARKS = (
    Benchmark("disp_noc_0", "D1", "noc", ("disp_0",)),
    Benchmark("disp_occ_0", "D1", "occ", ("disp_0",)),
    Benchmark("disp_noc_1", "D2", "noc", ("disp_1",)),
    Benchmark("disp_occ_1", "D2", "occ", ("disp_1",)),
    Benchmark("flow_noc", "Fl", "noc", ("flow",)),
    Benchmark("flow_occ", "Fl", "occ", ("flow",)),
    Benchmark("scene_flow_noc", "SF", "noc", ("disp_0", "disp_1", "flow")),
    Benchmark("scene_flow_occ", "SF", "occ", ("disp_0", "disp_1", "flow")),
)
BENCHMARK_BY_NAME = {b.name: b for b in BENCHMARKS}
_GT_OF = {"D1": "disp_{}_0", "D2": "disp_{}_1", "Fl": "flow_{}"}
_PRED_OF = {"D1": "disp_0", "D2": "disp_1", "Fl": "flow"}


def benchmarks_for(pred_folders) -> list[Benchmark]:
    """The benchmarks the devkit runs for the prediction folders that exist."""
    present = set(pred_folders)
    return [b for b in BENCHMARKS if set(b.pred_folders) <= present]


def count_outliers(outlier: np.ndarray, foreground: np.ndarray, est: np.ndarray) -> np.ndarray:
    """The 12 counts (in :data:`COUNT_FIELDS` order) from per-GT-pixel boolean arrays."""
    fg_est = foreground & est
    err_fg = outlier & foreground
    px_all = outlier.size
    err_all = int(np.count_nonzero(outlier))
    px_fg = int(np.count_nonzero(foreground))
    err_fg_n = int(np.count_nonzero(err_fg))
    px_all_est = int(np.count_nonzero(est))
    err_all_est = int(np.count_nonzero(outlier & est))
    px_fg_est = int(np.count_nonzero(fg_est))
    err_fg_est = int(np.count_nonzero(err_fg & est))
    return np.array(
        [
            err_all - err_fg_n, px_all - px_fg, err_all_est - err_fg_est, px_all_est - px_fg_est,
            err_fg_n, px_fg, err_fg_est, px_fg_est,
            err_all, px_all, err_all_est, px_all_est,
        ],
        dtype=np.int64,
    )  # fmt: skip


def _estimates_at(pred: PredictionMap, fill: BackgroundFill, index: np.ndarray, width: int):
    """(hole-filled estimate in px, originally valid) at flat pixel indices ``index``."""
    channels = 2 if pred.is_flow else 1
    est = pred.valid.reshape(-1)[index]
    gathered = pred.raw.reshape(-1, channels)[index]
    filled_valid = est.copy()
    holes = np.flatnonzero(~est)
    if holes.size:  # only pixels the prediction lacks need the devkit's hole filling
        rows, cols = np.divmod(index[holes], width)
        values, ok = fill.at(pred.raw, rows, cols)
        gathered[holes] = values.reshape(-1, channels)
        filled_valid[holes] = ok
    filled = pred.decode(gathered)
    if pred.is_flow:
        filled[~filled_valid] = 0.0  # invalid flow reads as (0, 0) in the devkit
    else:
        filled = filled[:, 0]
        filled[~filled_valid] = -1.0  # the devkit's invalid disparity
    return filled, est


def _subset_positions(superset: np.ndarray, index: np.ndarray, size: int) -> np.ndarray | None:
    """Positions of ``index`` in ``superset`` (flat pixel indices of one image), or None if not a subset."""
    lookup = np.full(size, -1, dtype=np.int32)
    lookup[superset] = np.arange(superset.size, dtype=np.int32)
    positions = lookup[index]
    return positions if (positions >= 0).all() else None


def score_frame(gt: FrameGroundTruth, pred: FramePrediction) -> dict[str, np.ndarray]:
    """The 12 integer counts of every benchmark the prediction allows, for one frame."""
    present = [f for f in ("disp_0", "disp_1", "flow") if getattr(pred, f) is not None]
    wanted = benchmarks_for(present)
    counts: dict[str, np.ndarray] = {}
    per_map: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = {}
    width = gt.shape[1]
    size = gt.shape[0] * width
    for metric in ("D1", "D2", "Fl"):
        if not any(b.metric == metric for b in wanted):
            continue
        prediction = getattr(pred, _PRED_OF[metric])
        fill = BackgroundFill(prediction.valid)
        occ = gt.maps[_GT_OF[metric].format("occ")]
        filled_occ, est_occ = _estimates_at(prediction, fill, occ.index, width)
        foreground_occ = gt.foreground(occ.index)
        for kind in ("occ", "noc"):
            sparse = gt.maps[_GT_OF[metric].format(kind)]
            # noc pixels are normally a subset of occ ones: reuse their filled estimates.
            positions = None if kind == "occ" else _subset_positions(occ.index, sparse.index, size)
            if kind == "occ":
                filled, est, foreground = filled_occ, est_occ, foreground_occ
            elif positions is not None:
                filled, est, foreground = filled_occ[positions], est_occ[positions], foreground_occ[positions]
            else:
                filled, est = _estimates_at(prediction, fill, sparse.index, width)
                foreground = gt.foreground(sparse.index)
            if prediction.is_flow:
                outlier = flow_outliers(sparse.values, filled)
            else:
                outlier = disparity_outliers(sparse.values, filled)
            per_map[metric, kind] = (outlier, est, sparse.index, foreground)
    for bench in wanted:
        if bench.metric == "SF":
            counts[bench.name] = _scene_flow_counts(gt, per_map, bench.gt)
        else:
            outlier, est, _, foreground = per_map[bench.metric, bench.gt]
            counts[bench.name] = count_outliers(outlier, foreground, est)
    return counts


def _scene_flow_counts(gt: FrameGroundTruth, per_map, gt_kind: str) -> np.ndarray:
    """SF over D1's GT pixels that also have D2 and Fl GT; outlier if any of the three is; est = D1's."""
    size = gt.shape[0] * gt.shape[1]
    outlier_d1, est_d1, index_d1, foreground_d1 = per_map["D1", gt_kind]
    keep = np.ones(index_d1.size, dtype=bool)
    any_outlier = outlier_d1.copy()
    for metric in ("D2", "Fl"):
        outlier, _, index, _ = per_map[metric, gt_kind]
        valid = np.zeros(size, dtype=bool)
        valid[index] = True
        is_outlier = np.zeros(size, dtype=bool)
        is_outlier[index[outlier]] = True
        keep &= valid[index_d1]
        any_outlier |= is_outlier[index_d1]
    return count_outliers(any_outlier[keep], foreground_d1[keep], est_d1[keep])
