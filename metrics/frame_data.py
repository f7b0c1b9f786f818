"""One frame's decoded inputs in the sparse form the scorers use.

Ground truth is kept only at its valid pixels (flat indices + values): KITTI GT covers ~20 % of the image,
so the outlier arithmetic runs on a fifth of the pixels, and the same arrays are what the GT cache stores.
Predictions stay dense (they must be hole-filled as whole maps first).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

from metrics import kitti_png
from metrics.errors import InputError
from metrics.kitti_layout import GT_MAPS, OBJ_MAP, GroundTruthFolder, PredictionSource


@dataclass
class SparseMap:
    """A ground-truth map at its valid pixels: flat indices (sorted) and values (N or N x 2 float32)."""

    index: np.ndarray
    values: np.ndarray


@dataclass
class FrameGroundTruth:
    shape: tuple[int, int]
    maps: dict[str, SparseMap]
    obj_map: np.ndarray | None  # H x W uint8/uint16, or None when the GT has no obj_map/
    file_hashes: dict[str, str] = field(default_factory=dict)

    def foreground(self, index: np.ndarray) -> np.ndarray:
        if self.obj_map is None:
            return np.zeros(index.shape, dtype=bool)
        return self.obj_map.reshape(-1)[index] > 0


@dataclass
class FramePrediction:
    """Dense prediction maps of one frame; absent folders are None."""

    disp_0: tuple[np.ndarray, np.ndarray] | None = None  # (values, valid)
    disp_1: tuple[np.ndarray, np.ndarray] | None = None
    flow: tuple[np.ndarray, np.ndarray] | None = None  # (H x W x 2 values, valid)
    file_hashes: dict[str, str] = field(default_factory=dict)


def sparse_from_raw_disparity(raw: np.ndarray) -> SparseMap:
    index = np.flatnonzero(raw)
    return SparseMap(index, raw.reshape(-1)[index].astype(np.float32) / np.float32(kitti_png.DISPARITY_SCALE))


def sparse_from_raw_flow(raw: np.ndarray) -> SparseMap:
    flat = raw.reshape(-1, 3)
    index = np.flatnonzero(flat[:, 0])
    uv = flat[index][:, 2:0:-1].astype(np.float32)
    return SparseMap(index, (uv - np.float32(kitti_png.FLOW_OFFSET)) / np.float32(kitti_png.FLOW_SCALE))


def _hash(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def read_gt_bytes(gt: GroundTruthFolder, frame_id: str) -> dict[str, bytes]:
    """The raw file contents of a frame's GT maps (keyed by map name)."""
    names = GT_MAPS + ((OBJ_MAP,) if gt.has_obj_map else ())
    out = {}
    for name in names:
        path = gt.path(name, frame_id)
        try:
            out[name] = path.read_bytes()
        except OSError:
            raise InputError(f"{path}: cannot read ground-truth file") from None
    return out


def decode_ground_truth(gt: GroundTruthFolder, frame_id: str, contents: dict[str, bytes]) -> FrameGroundTruth:
    """Decode and check a frame's GT maps (all maps must share one size)."""
    maps: dict[str, SparseMap] = {}
    shape = None
    reference = None
    for name in GT_MAPS:
        label = str(gt.path(name, frame_id))
        if name.startswith("disp"):
            raw = kitti_png.read_disparity_raw(contents[name], label)
            sparse = sparse_from_raw_disparity(raw)
        else:
            raw = kitti_png.read_flow_raw(contents[name], label)
            sparse = sparse_from_raw_flow(raw)
        if shape is None:
            shape, reference = raw.shape[:2], label
        elif raw.shape[:2] != shape:
            raise InputError(f"{label}: size {_size(raw.shape)} differs from {reference} ({_size(shape)})")
        maps[name] = sparse
    obj_map = None
    if OBJ_MAP in contents:
        label = str(gt.path(OBJ_MAP, frame_id))
        obj_map = kitti_png.read_obj_map(contents[OBJ_MAP], label)
        if obj_map.shape != shape:
            raise InputError(
                f"{label}: size {_size(obj_map.shape)} differs from {reference} ({_size(shape)})"
            )
    hashes = {f"{name}/{frame_id}_10.png": _hash(data) for name, data in contents.items()}
    return FrameGroundTruth(shape, maps, obj_map, hashes)


def _size(shape) -> str:
    return f"{shape[1]}x{shape[0]}"


def read_prediction(source: PredictionSource, frame_id: str, shape: tuple[int, int]) -> FramePrediction:
    """Decode a frame's prediction maps and check them against the GT size."""
    prediction = FramePrediction()
    for folder in source.folders:
        label = source.label(folder, frame_id)
        try:
            data = source.read(folder, frame_id)
        except (OSError, KeyError):
            raise InputError(f"{label}: cannot read prediction file") from None
        prediction.file_hashes[f"{folder}/{frame_id}_10.png"] = _hash(data)
        if folder == "flow":
            raw = kitti_png.read_flow_raw(data, label)
            maps = kitti_png.flow_from_raw(raw)
        else:
            raw = kitti_png.read_disparity_raw(data, label)
            maps = kitti_png.disparity_from_raw(raw)
        if raw.shape[:2] != shape:
            raise InputError(
                f"{label}: size {_size(raw.shape)} differs from the ground truth ({_size(shape)})"
            )
        setattr(prediction, folder, maps)
    return prediction
