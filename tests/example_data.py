"""A small KITTI-format example made in code: smooth GT maps with invalid pixels, an object map, and a
prediction that is the GT plus noise, gross errors and holes, needing no download. Used by tests;
``monosf demo`` uses the rendered scene of :mod:`monosf.bench.data.synthetic_scene` instead.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from monosf.metrics.io import kitti_png


def _smooth_field(rng: np.random.Generator, height: int, width: int, low: float, high: float) -> np.ndarray:
    y, x = np.mgrid[0:height, 0:width].astype(np.float64)
    field = np.zeros((height, width))
    for _ in range(4):
        fy, fx, phase = rng.uniform(0.5, 3.0), rng.uniform(0.5, 3.0), rng.uniform(0, 2 * np.pi)
        field += np.sin(2 * np.pi * (fy * y / height + fx * x / width) + phase)
    field = (field - field.min()) / max(np.ptp(field), 1e-9)
    return low + (high - low) * field


def write_example(
    root: str | os.PathLike, n_frames: int = 3, height: int = 60, width: int = 200, seed: int = 0
) -> tuple[Path, Path]:
    """Write ``root/gt`` (KITTI training layout) and ``root/pred`` (disp_0, disp_1, flow); return both paths."""
    rng = np.random.default_rng(seed)
    root = Path(root)
    gt_dir, pred_dir = root / "gt", root / "pred"
    for i in range(n_frames):
        name = f"{i:06d}_10.png"
        obj = np.zeros((height, width), dtype=np.uint8)
        for k in range(1, 3):
            y0, x0 = rng.integers(0, height // 2), rng.integers(0, width - width // 4)
            obj[y0 : y0 + height // 3, x0 : x0 + width // 5] = k
        disp0 = _smooth_field(rng, height, width, 5.0, 80.0)
        disp1 = disp0 * rng.uniform(0.9, 1.1)
        flow = np.stack(
            [_smooth_field(rng, height, width, -30, 30), _smooth_field(rng, height, width, -8, 8)], 2
        )
        flow[obj > 0] += rng.uniform(-10, 10, size=2)
        occ_valid = rng.random((height, width)) > 0.3
        occ_valid[: height // 6] = False  # no GT in the "sky", as in KITTI
        noc_valid = occ_valid & (rng.random((height, width)) > 0.15)
        for name_dir, values, valid in (
            ("disp_occ_0", disp0, occ_valid),
            ("disp_noc_0", disp0, noc_valid),
            ("disp_occ_1", disp1, occ_valid),
            ("disp_noc_1", disp1, noc_valid),
        ):
            kitti_png.write_disparity(gt_dir / name_dir / name, values, valid)
        kitti_png.write_flow(gt_dir / "flow_occ" / name, flow, occ_valid)
        kitti_png.write_flow(gt_dir / "flow_noc" / name, flow, noc_valid)
        kitti_png.write_obj_map(gt_dir / "obj_map" / name, obj)

        def perturb(values: np.ndarray) -> np.ndarray:
            noisy = values + rng.normal(0, 1.0, values.shape)
            gross = rng.random(values.shape[:2]) < 0.1
            noisy[gross] *= 1.5
            return noisy

        holes = rng.random((height, width)) < 0.05
        holes[height // 2] = True  # an empty row: stays invalid after the devkit's interpolation
        pred_disp0 = np.where(holes, np.nan, np.clip(perturb(disp0), 0, None))
        kitti_png.write_disparity(pred_dir / "disp_0" / name, pred_disp0)
        kitti_png.write_disparity(pred_dir / "disp_1" / name, np.clip(perturb(disp1), 0, None))
        pred_flow = perturb(flow)
        pred_flow[holes] = np.nan
        kitti_png.write_flow(pred_dir / "flow" / name, pred_flow)
    return gt_dir, pred_dir
