"""Intrinsics of Self-Mono-SF inputs: the embedded width lookup equals the real KITTI calibration files."""

from __future__ import annotations

import numpy as np
import pytest
from monosf.adapters.selfmonosf.intrinsics import (
    calibration_date_for_width,
    intrinsics_for_width,
    resolve_intrinsics,
)
from monosf.metrics.errors import InputError
from monosf.metrics.io import calib

from tests.conftest import shared_path

WIDTHS = {1242: "2011_09_26", 1224: "2011_09_28", 1238: "2011_09_29", 1226: "2011_09_30", 1241: "2011_10_03"}


@pytest.mark.parametrize(("width", "date"), WIDTHS.items())
def test_width_lookup_equals_p_rect_02_of_the_raw_calibration(width, date):
    calib_file = shared_path("kitti", "raw_calib", f"calib_cam_to_cam_{date}.txt")
    assert calibration_date_for_width(width) == date
    np.testing.assert_array_equal(intrinsics_for_width(width), calib.intrinsics(calib_file, camera=2))


def test_unknown_width_asks_for_a_calibration_file():
    with pytest.raises(
        InputError, match=r"image width 1000 px has no official calibration .*calib_cam_to_cam"
    ):
        intrinsics_for_width(1000)


def test_frame_calibration_wins_over_the_width_lookup():
    calib_file = shared_path("kitti", "scene_flow_2015", "training", "calib_cam_to_cam", "000002.txt")
    k_frame = calib.intrinsics(calib_file)
    k, source = resolve_intrinsics(k_frame, 1242, "000002")
    assert source == "calib_cam_to_cam"
    np.testing.assert_array_equal(k, k_frame)
    k, source = resolve_intrinsics(None, 1242, "000002")
    assert source == "width-lookup:2011_09_26"
    np.testing.assert_array_equal(k, intrinsics_for_width(1242))


def test_invalid_frame_intrinsics_are_rejected():
    with pytest.raises(InputError, match="frame 000005: intrinsics must be a finite 3 x 3 K"):
        resolve_intrinsics(np.zeros((3, 3)), 1242, "000005")
