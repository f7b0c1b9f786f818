"""KITTI PNG readers and writers: round trips, the devkit's writer rules, clipping, bad files."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from monosf.metrics.errors import InputError
from monosf.metrics.io import kitti_png


def test_disparity_round_trip_and_zero_written_as_one(tmp_path):
    disp = np.array([[0.0, 1.5, 255.99609375], [np.nan, 10.25, -1.0]], dtype=np.float32)
    path = tmp_path / "d.png"
    kitti_png.write_disparity(path, disp)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.ndim == 2
    assert raw.tolist() == [
        [1, 384, 65535],
        [0, 2624, 0],
    ]  # valid 0 -> 1 (max(d * 256, 1)); NaN / negative -> 0
    values, valid = kitti_png.read_disparity(path)
    assert valid.tolist() == [[True, True, True], [False, True, False]]
    np.testing.assert_array_equal(values[valid], [1 / 256, 1.5, 255.99609375, 10.25])


def test_disparity_of_256_px_or_more_is_clipped_with_a_warning(tmp_path):
    with pytest.warns(UserWarning, match="clipped"):
        kitti_png.write_disparity(tmp_path / "d.png", np.array([[300.0, 5.0]]))
    values, _ = kitti_png.read_disparity(tmp_path / "d.png")
    assert values[0, 0] == np.float32(65535 / 256)


def test_flow_round_trip_channel_order_and_validity(tmp_path):
    flow = np.array([[[1.5, -2.25], [np.nan, 0.0]], [[-100.0, 40.0], [0.0, 0.0]]], dtype=np.float32)
    path = tmp_path / "f.png"
    kitti_png.write_flow(path, flow)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)  # B, G, R = valid, v, u
    assert raw[0, 0].tolist() == [1, 32768 - 144, 32768 + 96]
    assert raw[0, 1].tolist() == [0, 0, 0]
    values, valid = kitti_png.read_flow(path)
    assert valid.tolist() == [[True, False], [True, True]]
    np.testing.assert_array_equal(values[0, 0], [1.5, -2.25])
    np.testing.assert_array_equal(values[0, 1], [0.0, 0.0])  # invalid reads as (0, 0)
    np.testing.assert_array_equal(values[1, 0], [-100.0, 40.0])


def test_flow_beyond_512_px_is_clipped_with_a_warning(tmp_path):
    with pytest.warns(UserWarning, match="clipped"):
        kitti_png.write_flow(tmp_path / "f.png", np.array([[[600.0, -700.0]]]))
    values, _ = kitti_png.read_flow(tmp_path / "f.png")
    np.testing.assert_array_equal(values[0, 0], [(65535 - 32768) / 64, -512.0])


@pytest.mark.parametrize(
    ("image", "reader", "message"),
    [
        (np.zeros((4, 5), np.uint8), kitti_png.read_disparity_raw, "8-bit 1-channel"),
        (np.zeros((4, 5, 3), np.uint16), kitti_png.read_disparity_raw, "16-bit 3-channel"),
        (np.zeros((4, 5), np.uint16), kitti_png.read_flow_raw, "16-bit 1-channel"),
        (np.zeros((4, 5, 3), np.uint8), kitti_png.read_flow_raw, "8-bit 3-channel"),
    ],
)
def test_wrong_png_kinds_are_rejected_with_the_file_named(tmp_path, image, reader, message):
    path = tmp_path / "x.png"
    cv2.imwrite(str(path), image)
    with pytest.raises(InputError, match=message) as info:
        reader(path)
    assert str(path) in str(info.value)


def test_corrupt_truncated_and_empty_files(tmp_path):
    good = tmp_path / "good.png"
    kitti_png.write_disparity(good, np.full((50, 60), 7.0))
    truncated = tmp_path / "truncated.png"
    truncated.write_bytes(good.read_bytes()[:60])
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    garbage = tmp_path / "garbage.png"
    garbage.write_bytes(b"not a png at all")
    for path, message in ((truncated, "corrupt or truncated"), (empty, "empty file"), (garbage, "corrupt")):
        with pytest.raises(InputError, match=message):
            kitti_png.read_disparity_raw(path)
    with pytest.raises(InputError, match="not found"):
        kitti_png.read_disparity_raw(tmp_path / "missing.png")
