"""GT depth from the three real KITTI scans, against a recomputation written here from the documented rules."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from monosf.metrics.depth.velodyne import (
    project_to_depth_map,
    read_velodyne_points,
    velodyne_depth_map,
    velodyne_to_image_matrix,
)
from monosf.metrics.io import calib, kitti_png

from tests.conftest import shared_path

FRAMES = ("000002", "000003", "000007")


def _training(*parts: str):
    return shared_path("kitti", "scene_flow_2015", "training", *parts)


def reference_depth_map(scan, cam_to_cam, velo_to_cam, depth_axis: str) -> np.ndarray:
    """depth_protocols.md, step by step, with a plain loop for the writing and duplicate rules."""
    entries = calib.read_calib(cam_to_cam)
    velo = calib.read_calib(velo_to_cam)
    width, height = (int(v) for v in entries["S_rect_02"])
    rect = np.eye(4)
    rect[:3, :3] = entries["R_rect_00"].reshape(3, 3)
    rigid = np.eye(4)
    rigid[:3, :3] = velo["R"].reshape(3, 3)
    rigid[:3, 3] = velo["T"]
    matrix = np.dot(np.dot(entries["P_rect_02"].reshape(3, 4), rect), rigid)

    points = np.fromfile(scan, dtype=np.float32).reshape(-1, 4)
    points = points[points[:, 0] >= 0].copy()
    points[:, 3] = 1
    image = np.dot(matrix, points.T).T
    depth = np.zeros((height, width))
    kept = []  # (row, col, value) in scan order
    for k in range(len(image)):
        u, v, z = image[k]
        if z == 0:
            continue
        col = round(u / z) - 1  # Python's round is half-to-even, like np.round
        row = round(v / z) - 1
        value = float(points[k, 0]) if depth_axis == "lidar-x" else z
        if 0 <= col < width and 0 <= row < height:
            depth[row, col] = value
            kept.append((row, col, value))
    index = [row * (width - 1) + col - 1 for row, col, _ in kept]
    for linear, count in Counter(index).items():
        if count > 1:
            group = [kept[i] for i in range(len(kept)) if index[i] == linear]
            depth[group[0][0], group[0][1]] = min(value for _, _, value in group)
    depth[depth < 0] = 0
    return depth.astype(np.float32)


@pytest.mark.parametrize("depth_axis", ["lidar-x", "camera-z"])
@pytest.mark.parametrize("frame", FRAMES)
def test_real_scan_matches_recomputation(frame, depth_axis):
    scan = _training("velodyne_points", f"{frame}.bin")
    cam_to_cam = _training("calib_cam_to_cam", f"{frame}.txt")
    velo_to_cam = _training("calib_velo_to_cam", f"{frame}.txt")
    ours = velodyne_depth_map(scan, cam_to_cam, velo_to_cam, depth_axis)
    expected = reference_depth_map(scan, cam_to_cam, velo_to_cam, depth_axis)
    assert ours.dtype == np.float32 and ours.shape == (375, 1242)
    np.testing.assert_array_equal(ours, expected)
    assert 0.03 < np.mean(ours > 0) < 0.06  # a KITTI scan covers about 4 % of the image


def test_depth_axes_differ_by_the_camera_offset():
    frame = FRAMES[0]
    args = (_training("velodyne_points", f"{frame}.bin"), _training("calib_cam_to_cam", f"{frame}.txt"))
    velo = _training("calib_velo_to_cam", f"{frame}.txt")
    lidar = velodyne_depth_map(*args, velo, "lidar-x")
    camera = velodyne_depth_map(*args, velo, "camera-z")
    both = (lidar > 0) & (camera > 0)
    # The velodyne sits ~0.27 m behind camera 0 (T_z), so camera z is smaller than lidar x by about that.
    assert np.median(lidar[both] - camera[both]) == pytest.approx(0.27, abs=0.03)


@pytest.mark.parametrize("frame", FRAMES)
def test_velodyne_depth_agrees_with_gt_disparity(frame):
    cam_to_cam = _training("calib_cam_to_cam", f"{frame}.txt")
    depth = velodyne_depth_map(
        _training("velodyne_points", f"{frame}.bin"),
        cam_to_cam,
        _training("calib_velo_to_cam", f"{frame}.txt"),
        "camera-z",
    )
    disparity, valid = kitti_png.read_disparity(_training("disp_occ_0", f"{frame}_10.png"))
    both = valid & (depth > 0)
    assert both.sum() > 5000
    from_disparity = calib.focal_length(cam_to_cam) * 0.54 / disparity[both]
    relative = from_disparity / depth[both] - 1
    # 0.54 m is ~1.4 % above the rig's true baseline (0.5327 m), hence the small positive median.
    assert abs(np.median(relative)) < 0.025
    assert np.mean(np.abs(relative) < 0.05) > 0.85


def test_duplicate_rule_uses_monodepth2_linear_index():
    # Image 3 x 4 (W = 4), identity projection: a point (x, y, 1) lands at col = round(x) - 1, row = round(y) - 1.
    matrix = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]])

    def point(col, row, depth):  # camera-z = the point's z, so scale x and y by it to keep the pixel
        return [(col + 1) * depth, (row + 1) * depth, depth, 0.5]

    points = np.array(
        [
            point(3, 0, 7.0),  # pixel (0, 3): index 0*3 + 3 - 1 = 2
            point(0, 1, 5.0),  # pixel (1, 0): index 1*3 + 0 - 1 = 2, the same quirk index
            point(1, 2, 9.0),  # pixel (2, 1): index 6, alone
            point(1, 2, 4.0),  # same pixel, later: overwrites, then min over the pair = 4
            point(2, 2, 6.0),  # pixel (2, 2): index 7, alone
        ],
        dtype=np.float32,
    )
    depth = project_to_depth_map(points, matrix, (3, 4), "camera-z")
    expected = np.zeros((3, 4))
    expected[0, 3] = 5.0  # first point of index 2 gets min(7, 5)
    expected[1, 0] = 5.0  # keeps its own written value
    expected[2, 1] = 4.0
    expected[2, 2] = 6.0
    np.testing.assert_array_equal(depth, expected)
    # lidar-x axis writes the point's x instead
    lidar = project_to_depth_map(points[2:3], matrix, (3, 4), "lidar-x")
    assert lidar[2, 1] == pytest.approx(18.0)


def test_projection_matrix_is_p_rect_times_r_rect_times_velo_to_cam():
    cam_to_cam = _training("calib_cam_to_cam", "000002.txt")
    velo_to_cam = _training("calib_velo_to_cam", "000002.txt")
    rotation, translation = calib.velo_to_cam(velo_to_cam)
    assert rotation.shape == (3, 3) and translation.tolist() == [-4.069766e-03, -7.631618e-02, -2.717806e-01]
    point = np.array([10.0, 1.0, -1.0, 1.0])
    camera = np.r_[rotation @ point[:3] + translation, 1.0]
    rectified = calib.rectification_matrix(cam_to_cam) @ camera
    expected = calib.projection_matrix(cam_to_cam) @ rectified
    np.testing.assert_allclose(
        velodyne_to_image_matrix(cam_to_cam, velo_to_cam) @ point, expected, rtol=1e-12
    )


def test_bad_scan_file_is_input_error(tmp_path):
    from monosf.metrics.errors import InputError

    bad = tmp_path / "scan.bin"
    bad.write_bytes(b"\0" * 10)
    with pytest.raises(InputError, match="scan.bin"):
        read_velodyne_points(bad)
    with pytest.raises(InputError, match="not found"):
        read_velodyne_points(tmp_path / "missing.bin")
