"""Helpers of the ablation-variant tests: fixture paths, hash-weight checkpoints, golden comparison.

Tolerance (variants/README.md): 1-thread and 2-thread runs of the official code differ by at most 1.4e-5
of each array's maximum |value| (float32 summation order, and the warp mask at 0.999). A port can differ
from the reference run by at most that spread again, so every array must satisfy

    max |ours - golden| <= 2 * 1.4e-5 * max |golden|.

Disparities are also compared element-wise (|ours - golden| <= 1e-4 |golden|): hash weights saturate
sigmoids (MonoDepth disparities reach 1e-25), where a bound relative to the maximum says nothing. 1e-4 is
float32 round-off (~6e-8) amplified by a sigmoid logit of magnitude up to ~60 plus the thread spread.
Scene and optical flow cross zero, so they get the max-relative bound only.
"""

from __future__ import annotations

import numpy as np

from tests.conftest import shared_path

THREAD_SPREAD = 1.4e-5
MAX_RELATIVE_TOLERANCE = 2 * THREAD_SPREAD
DISPARITY_ELEMENT_RTOL = 1e-4
DEMO_FRAMES = ("kitti", "selfmonosf_demo_000139", "image_2")
KITTI_2011_09_26_K = np.array([[721.5377, 0.0, 609.5593], [0.0, 721.5377, 172.8540], [0.0, 0.0, 1.0]])


def variant_dir(folder: str):
    """``reference/selfmonosf/variants/<folder>`` (the test skips when the reference data is absent)."""
    return shared_path("reference", "selfmonosf", "variants", folder)


def demo_image_path(suffix: str):
    """Frame 000139 of the official demo, ``suffix`` "10" (t) or "11" (t+1)."""
    return shared_path(*DEMO_FRAMES, f"000139_{suffix}.png")


def hash_checkpoint(folder: str, directory) -> str:
    """An official-layout checkpoint of hash weights for the manifest of ``folder``, written in ``directory``."""
    from monosf.adapters.hash_weights import read_manifest, write_hash_checkpoint

    rows = read_manifest(variant_dir(folder) / "manifest.tsv")
    return str(write_hash_checkpoint(rows, directory / f"{folder}_hash.ckpt"))


def compare_to_golden(name: str, ours: np.ndarray, golden: np.ndarray) -> list[str]:
    """Problems of ``ours`` against the golden array (empty when it matches, see the module docstring)."""
    ours = np.asarray(ours, dtype=np.float64)
    golden = np.asarray(golden, dtype=np.float64)
    if ours.shape != golden.shape:
        return [f"{name}: shape {ours.shape}, golden {golden.shape}"]
    problems = []
    scale = float(np.abs(golden).max())
    error = float(np.abs(ours - golden).max())
    if error > MAX_RELATIVE_TOLERANCE * scale:
        problems.append(
            f"{name}: max |diff| {error:.3g} > {MAX_RELATIVE_TOLERANCE:g} * max |golden| ({scale:.3g})"
        )
    if "disp" in name:
        relative = float((np.abs(ours - golden) / np.maximum(np.abs(golden), 1e-30)).max())
        if relative > DISPARITY_ELEMENT_RTOL:
            problems.append(
                f"{name}: element-wise relative error {relative:.3g} > {DISPARITY_ELEMENT_RTOL:g}"
            )
    return problems
