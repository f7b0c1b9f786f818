"""Reading model inputs from a KITTI 2015-style folder.

Layout: ``image_2/<id>_10.png`` (t) and ``<id>_11.png`` (t+1); optionally ``image_3/`` (right camera)
and ``calib_cam_to_cam/<id>.txt`` (intrinsics from ``P_rect_02``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import cv2
import numpy as np

from adapters.base import FramePair
from metrics import calib
from metrics.errors import InputError

_FRAME = re.compile(r"^(\d+)_10\.png$")


def list_frames(data_dir: str | os.PathLike) -> list[str]:
    """Frame ids with an ``image_2/<id>_10.png``, sorted."""
    images = Path(data_dir) / "image_2"
    if not images.is_dir():
        raise InputError(f"{images}: folder not found (expected a KITTI folder with image_2/<id>_10.png)")
    ids = sorted(m.group(1) for name in os.listdir(images) if (m := _FRAME.match(name)))
    if not ids:
        raise InputError(f"{images}: no <id>_10.png images")
    return ids


def read_rgb(path: str | os.PathLike) -> np.ndarray:
    """An 8-bit image as H x W x 3 RGB."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: file not found")
    image = cv2.imdecode(np.fromfile(path, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"{path}: not a readable image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def load_pair(data_dir: str | os.PathLike, frame_id: str, right: bool = False) -> FramePair:
    """The frame pair ``frame_id`` (and the right images when ``right``)."""
    root = Path(data_dir)
    left_t = read_rgb(root / "image_2" / f"{frame_id}_10.png")
    left_t1 = read_rgb(root / "image_2" / f"{frame_id}_11.png")
    if left_t.shape != left_t1.shape:
        raise InputError(
            f"{root / 'image_2' / f'{frame_id}_11.png'}: size {left_t1.shape[:2]} differs from frame t"
        )
    calib_file = root / "calib_cam_to_cam" / f"{frame_id}.txt"
    k = calib.intrinsics(calib_file) if calib_file.is_file() else None
    right_t = right_t1 = None
    if right:
        right_t = read_rgb(root / "image_3" / f"{frame_id}_10.png")
        right_t1 = read_rgb(root / "image_3" / f"{frame_id}_11.png")
    return FramePair(frame_id, left_t, left_t1, k, right_t, right_t1)
