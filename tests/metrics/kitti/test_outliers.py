"""The outlier rule on hand-computed cases, including the float32 tie that decides exactness."""

from __future__ import annotations

import numpy as np
from monosf.metrics.kitti.outliers import disparity_outliers, flow_outliers


def test_disparity_rule_needs_both_thresholds():
    gt = np.array([10.0, 10.0, 100.0, 100.0], dtype=np.float32)
    est = np.array([13.5, 12.0, 104.0, 106.0], dtype=np.float32)
    # err 3.5 / 10 = 35 % -> outlier; err 2 -> inlier (abs); err 4 / 100 = 4 % -> inlier (rel); err 6 / 100 -> outlier
    assert disparity_outliers(gt, est).tolist() == [True, False, False, True]


def test_exact_tie_is_an_outlier_for_the_devkit_and_an_inlier_for_float32_comparison():
    gt = np.array([80.0], dtype=np.float32)
    est = np.array([84.0], dtype=np.float32)  # err = 4, err / gt = 0.05f = 0.0500000007 > 0.05
    assert disparity_outliers(gt, est, tie_is_outlier=True).tolist() == [True]
    assert disparity_outliers(gt, est, tie_is_outlier=False).tolist() == [False]


def test_absolute_threshold_is_strict():
    gt = np.array([20.0], dtype=np.float32)
    assert disparity_outliers(gt, np.array([23.0], dtype=np.float32)).tolist() == [
        False
    ]  # err = 3 is not > 3


def test_flow_rule_and_zero_magnitude_ground_truth():
    gt = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [30.0, 40.0], [60.0, 80.0]], dtype=np.float32)
    est = np.array([[4.0, 0.0], [3.0, 0.0], [0.0, 0.0], [33.0, 44.0], [63.0, 84.0]], dtype=np.float32)
    # |gt| = 0: err 4 > 3 and 4/0 = inf -> outlier; err 3 -> inlier; err 0 -> 0/0 = NaN -> inlier;
    # err 5 / 50 = 10 % -> outlier; err 5 / 100 = 5 % exactly -> the float32 tie -> outlier.
    assert flow_outliers(gt, est).tolist() == [True, False, False, True, True]
    assert flow_outliers(gt, est, tie_is_outlier=False).tolist() == [True, False, False, True, False]


def test_flow_epsilon_of_selfmonosf_keeps_zero_motion_consistent():
    gt = np.zeros((1, 2), dtype=np.float32)
    est = np.array([[0.0, 5.0]], dtype=np.float32)
    assert flow_outliers(gt, est, tie_is_outlier=False, magnitude_eps=1e-8).tolist() == [True]
