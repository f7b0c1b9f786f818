"""``monosf.metrics.kitti.scene_flow.score_frame`` (sparse, with a GT scoring plan) against a dense per-image computation.

The dense reference fills every prediction hole of the whole map with ``interpolate_background`` and
evaluates the outlier rule on full images; the scorer only looks at GT pixels and reuses work between
noc and occ. They must give the same 12 counts for every benchmark, also for GT that is not KITTI-shaped
(noc pixels outside occ, noc values that differ from occ ones, no object map).
"""

from __future__ import annotations

import numpy as np
import pytest
from monosf.metrics.io import kitti_png
from monosf.metrics.kitti import scene_flow
from monosf.metrics.kitti.frame_data import (
    FrameGroundTruth,
    prediction_from_arrays,
    sparse_from_raw_disparity,
    sparse_from_raw_flow,
)
from monosf.metrics.kitti.interpolation import interpolate_background
from monosf.metrics.kitti.outliers import disparity_outliers, flow_outliers

H, W = 24, 40


def _dense_counts(gt_raw: dict[str, np.ndarray], obj: np.ndarray | None, pred) -> dict[str, np.ndarray]:
    foreground = np.zeros((H, W), bool) if obj is None else obj > 0
    status = {}  # (metric, kind) -> (gt valid, outlier, est) as H x W maps
    for metric, pred_name, pattern in (
        ("D1", "disp_0", "disp_{}_0"),
        ("D2", "disp_1", "disp_{}_1"),
        ("Fl", "flow", "flow_{}"),
    ):
        p = getattr(pred, pred_name)
        filled_raw, filled_valid = interpolate_background(p.raw, p.valid)
        values = p.decode(filled_raw)
        for kind in ("occ", "noc"):
            raw = gt_raw[pattern.format(kind)]
            if metric == "Fl":
                valid = raw[..., 0] > 0
                gt_values = (raw[..., 2:0:-1].astype(np.float32) - 32768) / 64
                est = np.where(filled_valid[..., None], values, 0)
                outlier = flow_outliers(gt_values, est)
            else:
                valid = raw > 0
                est = np.where(filled_valid, values, -1)
                outlier = disparity_outliers(raw.astype(np.float32) / 256, est)
            status[metric, kind] = (valid, outlier & valid, p.valid)
    out = {}
    for kind in ("occ", "noc"):
        for metric, name in (("D1", f"disp_{kind}_0"), ("D2", f"disp_{kind}_1"), ("Fl", f"flow_{kind}")):
            out[name] = scene_flow.count_outliers(*_at_valid(*status[metric, kind], foreground))
        valid = status["D1", kind][0] & status["D2", kind][0] & status["Fl", kind][0]
        outlier = status["D1", kind][1] | status["D2", kind][1] | status["Fl", kind][1]
        out[f"scene_flow_{kind}"] = scene_flow.count_outliers(
            *_at_valid(valid, outlier, status["D1", kind][2], foreground)
        )
    return out


def _at_valid(valid, outlier, est, foreground):
    return outlier[valid], foreground[valid], est[valid]


def _frame(rng, noc_outside_occ=False, noc_values_differ=False, with_obj_map=True, maps_differ=False):
    occ = rng.random((H, W)) > 0.3
    occ[:4] = False
    noc = occ & (rng.random((H, W)) > 0.2)
    if noc_outside_occ:
        noc |= rng.random((H, W)) > 0.9
    disp0 = rng.uniform(2, 60, (H, W))
    disp1 = disp0 * 0.95
    flow = rng.uniform(-40, 40, (H, W, 2))
    # KITTI's D1, D2 and Fl maps share their pixels; with maps_differ each lacks some of the others'
    masks = {m: (occ, noc) for m in ("D1", "D2", "Fl")}
    if maps_differ:
        masks = {m: (occ & (rng.random((H, W)) > 0.1), noc & (rng.random((H, W)) > 0.1)) for m in masks}
    maps = {}
    for name, metric, values in (("disp_{}_0", "D1", disp0), ("disp_{}_1", "D2", disp1)):
        maps[name.format("occ")] = kitti_png.encode_disparity(values, masks[metric][0])
        noc_values = values + 5.0 if noc_values_differ else values
        maps[name.format("noc")] = kitti_png.encode_disparity(noc_values, masks[metric][1])
    maps["flow_occ"] = kitti_png.encode_flow(flow, masks["Fl"][0])
    maps["flow_noc"] = kitti_png.encode_flow(flow + (7.0 if noc_values_differ else 0.0), masks["Fl"][1])
    obj = (rng.random((H, W)) > 0.7).astype(np.uint8) if with_obj_map else None
    sparse = {
        name: sparse_from_raw_flow(raw) if name.startswith("flow") else sparse_from_raw_disparity(raw)
        for name, raw in maps.items()
    }
    gt = FrameGroundTruth((H, W), sparse, obj)

    def noisy(values, scale, hole_rate):
        out = values + rng.normal(0, scale, values.shape)
        out[rng.random(values.shape[:2]) < 0.15] += 25.0  # gross errors
        holes = rng.random((H, W)) < hole_rate
        holes[7] = True  # an empty row (stays invalid after the row pass) ...
        holes[:2] = True  # ... and empty rows on top (copied from below)
        out[holes] = np.nan
        return out

    pred = prediction_from_arrays(
        disp_0=noisy(disp0, 1.0, 0.3), disp_1=noisy(disp1, 1.0, 0.3), flow=noisy(flow, 2.0, 0.2)
    )
    return gt, maps, obj, pred


@pytest.mark.parametrize(
    "case",
    [
        {},
        {"noc_values_differ": True},
        {"noc_outside_occ": True},
        {"with_obj_map": False},
        {"maps_differ": True},
    ],
    ids=["kitti-like", "noc-values-differ", "noc-outside-occ", "no-obj-map", "maps-differ"],
)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sparse_scorer_equals_dense_reference(case, seed):
    gt, maps, obj, pred = _frame(np.random.default_rng(seed), **case)
    counts = scene_flow.score_frame(gt, pred)
    expected = _dense_counts(maps, obj, pred)
    assert sorted(counts) == sorted(expected)
    for name in expected:
        np.testing.assert_array_equal(counts[name], expected[name], err_msg=name)
    assert counts["disp_occ_0"][9] == int((maps["disp_occ_0"] > 0).sum())  # every GT pixel is scored


def test_noc_outliers_follow_their_own_values_when_they_differ_from_occ():
    gt, maps, obj, pred = _frame(np.random.default_rng(5), noc_values_differ=True)
    counts = scene_flow.score_frame(gt, pred)
    same_gt, _, _, _ = _frame(np.random.default_rng(5))
    # +5 px on every noc disparity makes many more noc outliers than the unshifted GT gives
    assert counts["disp_noc_0"][8] > scene_flow.score_frame(same_gt, pred)["disp_noc_0"][8]
