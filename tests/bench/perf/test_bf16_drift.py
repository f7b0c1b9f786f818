"""The drift measures of bench/perf/benchmarks/bf16_drift.py on small hand-made predictions and real PNGs."""

from __future__ import annotations

import numpy as np
import pytest
from monosf.adapters.base import Prediction
from monosf.bench.perf.benchmarks.bf16_drift import array_drift, outlier_changes
from monosf.metrics.io import kitti_png


def test_array_drift_by_hand():
    a = Prediction(disp_0=np.full((2, 2), 10.0), disp_1=np.full((2, 2), 4.0), flow=np.zeros((2, 2, 2)))
    flow = np.zeros((2, 2, 2))
    flow[0, 0] = (3.0, 4.0)  # end-point difference 5 px at one pixel
    b = Prediction(disp_0=np.array([[10.0, 11.0], [10.0, 10.0]]), disp_1=np.full((2, 2), 4.5), flow=flow)
    drift = array_drift(a, b)
    assert drift["disp_0_max_abs_px"] == 1.0 and drift["disp_0_mean_abs_px"] == 0.25
    assert drift["disp_0_max_rel"] == pytest.approx(0.1)
    assert drift["disp_1_max_abs_px"] == 0.5
    assert drift["flow_max_epe_px"] == 5.0 and drift["flow_mean_epe_px"] == 1.25


def test_outlier_status_changes_count_only_valid_pixels_that_flip(tmp_path):
    gt_disp = np.array([[100.0, 100.0, 20.0, 0.0]])  # last pixel invalid (0 = no GT)
    # fp32 errors 1 / 2 / 4 px; bf16 errors 1 / 6 / 4 px: only pixel 1 crosses 3 px and 5 %
    fp32 = np.array([[101.0, 102.0, 24.0, 50.0]])
    bf16 = np.array([[101.0, 106.0, 24.0, 90.0]])
    gt_flow = np.zeros((1, 4, 2))
    gt_flow[..., 0] = 100.0
    for sub in ("disp_occ_0", "disp_occ_1"):
        kitti_png.write_disparity(tmp_path / "gt" / sub / "000001_10.png", gt_disp, gt_disp > 0)
    kitti_png.write_flow(tmp_path / "gt" / "flow_occ" / "000001_10.png", gt_flow, gt_disp > 0)
    for name, disp in (("fp32", fp32), ("bf16", bf16)):
        for sub in ("disp_0", "disp_1"):
            kitti_png.write_disparity(tmp_path / name / sub / "000001_10.png", disp)
        flow = np.zeros((1, 4, 2))
        flow[..., 0] = disp - gt_disp + 100.0  # the same errors, in u
        kitti_png.write_flow(tmp_path / name / "flow" / "000001_10.png", flow)
    changes = outlier_changes(tmp_path / "gt", tmp_path / "fp32", tmp_path / "bf16", "000001")
    for metric in ("D1", "D2", "Fl"):
        assert changes[metric] == {"valid_pixels": 3, "changed": 1, "changed_share": pytest.approx(1 / 3)}
