"""KITTI calibration files (``calib_cam_to_cam.txt``, ``calib_velo_to_cam.txt``, per-frame copies).

Each line is ``key: numbers``; lines whose value is not numeric (``calib_time: ...``) are skipped.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from monosf.metrics.errors import InputError


def read_calib(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every numeric entry of a KITTI calibration file as a float64 vector."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: cannot read calibration file ({error.__class__.__name__})") from None
    entries: dict[str, np.ndarray] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if not sep:
            continue
        try:
            entries[key.strip()] = np.array([float(v) for v in value.split()], dtype=np.float64)
        except ValueError:
            continue
    if not entries:
        raise InputError(f"{path}: no calibration entries found")
    return entries


def _entry(calib: dict[str, np.ndarray], key: str, size: int, path: str | os.PathLike) -> np.ndarray:
    if key not in calib:
        raise InputError(f"{path}: calibration entry {key} missing")
    if calib[key].size != size:
        raise InputError(f"{path}: calibration entry {key} has {calib[key].size} values, expected {size}")
    return calib[key]


def projection_matrix(path: str | os.PathLike, camera: int = 2) -> np.ndarray:
    """``P_rect_0<camera>`` (3 x 4) from a ``calib_cam_to_cam`` file."""
    return _entry(read_calib(path), f"P_rect_0{camera}", 12, path).reshape(3, 4)


def intrinsics(path: str | os.PathLike, camera: int = 2) -> np.ndarray:
    """K (3 x 3): the left 3 x 3 block of ``P_rect_0<camera>``."""
    return projection_matrix(path, camera)[:, :3].copy()


def rectified_size(path: str | os.PathLike, camera: int = 2) -> tuple[int, int]:
    """(height, width) of the rectified images from ``S_rect_0<camera>`` (stored as width, height)."""
    width, height = _entry(read_calib(path), f"S_rect_0{camera}", 2, path)
    return int(height), int(width)


def focal_length(path: str | os.PathLike, camera: int = 2) -> float:
    """fx in pixels: ``P_rect_0<camera>[0, 0]`` of a ``calib_cam_to_cam`` file."""
    return float(projection_matrix(path, camera)[0, 0])


def rectification_matrix(path: str | os.PathLike) -> np.ndarray:
    """``R_rect_00`` padded to 4 x 4 (rotation in the top-left block, 1 at [3, 3])."""
    rect = np.eye(4)
    rect[:3, :3] = _entry(read_calib(path), "R_rect_00", 9, path).reshape(3, 3)
    return rect


def velo_to_cam(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """(R 3 x 3, T 3) of a ``calib_velo_to_cam`` file: ``x_cam = R @ x_velo + T``."""
    calib = read_calib(path)
    return _entry(calib, "R", 9, path).reshape(3, 3), _entry(calib, "T", 3, path).copy()


def velo_to_cam_matrix(path: str | os.PathLike) -> np.ndarray:
    """The 4 x 4 rigid transform ``[R | T; 0 0 0 1]`` of a ``calib_velo_to_cam`` file."""
    rotation, translation = velo_to_cam(path)
    matrix = np.eye(4)
    matrix[:3, :3] = rotation
    matrix[:3, 3] = translation
    return matrix
