"""Ground-truth depth maps from Velodyne scans, exactly as monodepth2's ``generate_depth_map`` builds them.

For points ``X`` (N x 4, x y z reflectance; reflectance replaced by 1 and points with x < 0 dropped):

    p = P_rect_0c · R_rect_00 (4 x 4) · [R | T]_velo→cam (4 x 4) · X        (3 x N, float64)
    col = round(p_x / p_z) − 1,  row = round(p_y / p_z) − 1                   (round half to even)

keeping ``0 <= col < W`` and ``0 <= row < H`` with (W, H) = ``S_rect_02``. The value written is the lidar
x (``depth_axis="lidar-x"``, monodepth2's ``vel_depth=True``) or the camera z ``p_z`` ("camera-z").
Points are written in scan order (a later point overwrites an earlier one at the same pixel); then, for
every "linear index" ``row · (W − 1) + col − 1`` that occurs more than once, the pixel of the *first* point
with that index gets the minimum value over all points with that index. That index is monodepth2's
``sub2ind`` quirk: pixel (r, W − 1) and (r + 1, 0) share it, and it is kept for exact compatibility.
Finally negative values become 0 (0 = no measurement).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from monosf.metrics.errors import InputError
from monosf.metrics.io import calib

DEPTH_AXES = ("lidar-x", "camera-z")


def read_velodyne_points(path: str | os.PathLike) -> np.ndarray:
    """A Velodyne scan ``.bin`` as N x 4 float32 rows (x, y, z, reflectance)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    data = np.fromfile(path, dtype=np.float32)
    if data.size == 0 or data.size % 4:
        raise InputError(
            f"{path}: {data.size * 4} bytes is not a whole number of (x, y, z, r) float32 points"
        )
    return data.reshape(-1, 4)


def velodyne_to_image_matrix(
    cam_to_cam: str | os.PathLike, velo_to_cam: str | os.PathLike, camera: int = 2
) -> np.ndarray:
    """The 3 x 4 matrix ``P_rect_0<camera> · R_rect_00 · [R | T]`` taking Velodyne points to image coordinates."""
    return (
        calib.projection_matrix(cam_to_cam, camera)
        @ calib.rectification_matrix(cam_to_cam)
        @ (calib.velo_to_cam_matrix(velo_to_cam))
    )


def project_to_depth_map(
    points: np.ndarray, velo_to_image: np.ndarray, size: tuple[int, int], depth_axis: str = "lidar-x"
) -> np.ndarray:
    """The float64 depth map (``size`` = (H, W)) of Velodyne ``points`` under the rules in the module docstring."""
    if depth_axis not in DEPTH_AXES:
        raise InputError(f"depth axis {depth_axis!r}: choose from {', '.join(DEPTH_AXES)}")
    if points.ndim != 2 or points.shape[1] != 4:
        raise InputError(f"velodyne points: expected N x 4, got shape {points.shape}")
    height, width = size
    velo = np.array(points[points[:, 0] >= 0], dtype=np.float32)
    velo[:, 3] = 1.0
    # Same expression and operand order as monodepth2, so float rounding (and hence round()) matches.
    projected = np.dot(velo_to_image, velo.T).T
    with np.errstate(divide="ignore", invalid="ignore"):
        projected[:, :2] = projected[:, :2] / projected[:, 2][..., np.newaxis]
    if depth_axis == "lidar-x":
        projected[:, 2] = velo[:, 0]
    projected[:, 0] = np.round(projected[:, 0]) - 1
    projected[:, 1] = np.round(projected[:, 1]) - 1
    inside = (projected[:, 0] >= 0) & (projected[:, 1] >= 0)
    inside &= (projected[:, 0] < width) & (projected[:, 1] < height)
    projected = projected[inside]
    cols = projected[:, 0].astype(np.int64)
    rows = projected[:, 1].astype(np.int64)
    values = projected[:, 2]

    depth = np.zeros((height, width), dtype=np.float64)
    # Later points overwrite earlier ones: write, for every pixel, its last point.
    pixel = rows * width + cols
    reversed_first = np.unique(pixel[::-1], return_index=True)[1]
    last = len(pixel) - 1 - reversed_first
    depth.ravel()[pixel[last]] = values[last]

    quirk_index = rows * (width - 1) + cols - 1
    order = np.argsort(quirk_index, kind="stable")
    sorted_index = quirk_index[order]
    starts = np.flatnonzero(np.r_[True, sorted_index[1:] != sorted_index[:-1]]) if len(order) else order
    counts = np.diff(np.r_[starts, len(order)])
    duplicated = counts > 1
    if duplicated.any():
        minima = np.minimum.reduceat(values[order], starts)[duplicated]
        first = order[starts[duplicated]]  # stable sort: the earliest point of each group
        depth[rows[first], cols[first]] = minima
    depth[depth < 0] = 0
    return depth


def velodyne_depth_map(
    scan: str | os.PathLike,
    cam_to_cam: str | os.PathLike,
    velo_to_cam: str | os.PathLike,
    depth_axis: str = "lidar-x",
    camera: int = 2,
) -> np.ndarray:
    """GT depth (float32 H x W, metres, 0 = none) of one scan, as monodepth2's ``export_gt_depth.py`` stores it.

    The image size is always ``S_rect_02`` (as in monodepth2, whichever camera projects).
    """
    height, width = calib.rectified_size(cam_to_cam, 2)
    matrix = velodyne_to_image_matrix(cam_to_cam, velo_to_cam, camera)
    return project_to_depth_map(read_velodyne_points(scan), matrix, (height, width), depth_axis).astype(
        np.float32
    )
