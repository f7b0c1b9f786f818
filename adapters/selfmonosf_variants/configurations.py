"""Named configurations of the paper's ablations: an adapter plus the official checkpoint it runs with.

The loss ablation (Table 2) and the augmentation ablation (Table 1) reuse the architectures of the
registered adapters with other checkpoints; the decoder ablations (Table 3, supplementary Table 9) each
have their own adapter. Checkpoint paths are relative to the folder of the official checkpoint archives
(``--checkpoint-dir``), spelled as in the official eval scripts (``checkpoints/<path>``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from monosf.metrics.errors import InputError

FULL_MODEL_KITTI = "full_model_kitti/checkpoint_kitti_split.ckpt"


@dataclass(frozen=True)
class Configuration:
    """One trained model of a paper table row: ``adapter`` run with ``checkpoint`` (relative path)."""

    name: str
    adapter: str
    checkpoint: str
    table: str  # paper table number ("1", "2", "3", "9" = supplementary)
    row: str  # the row (and side, for Table 1) as the paper labels it

    def checkpoint_path(self, checkpoint_dir: str | os.PathLike) -> Path:
        """The checkpoint file under ``checkpoint_dir``; InputError naming it when it is not there."""
        path = Path(checkpoint_dir) / self.checkpoint
        if not path.is_file():
            raise InputError(f"{path}: checkpoint of configuration {self.name!r} not found")
        return path


def _c(name: str, adapter: str, checkpoint: str, table: str, row: str) -> Configuration:
    return Configuration(name, adapter, checkpoint, table, row)


_DEPTH = "abl1_monodepth_augmentation"
_AUG = "abl1_monosf_augmentation"
_LOSS = "abl2_monosf_loss"
_SPLIT = "abl3_monosf_decoder_split"

CONFIGURATIONS: tuple[Configuration, ...] = (
    # Table 1: geometric augmentation (Aug.) x CAM-Convs (CC.); left side MonoDepth, right side scene flow.
    _c(
        "abl1-depth-basic",
        "monodepth-resnet18",
        f"{_DEPTH}/checkpoint_basic.ckpt",
        "1",
        "depth, no Aug., no CC.",
    ),
    _c("abl1-depth-aug", "monodepth-resnet18", f"{_DEPTH}/checkpoint_aug.ckpt", "1", "depth, Aug."),
    _c("abl1-depth-cc", "monodepth-resnet18-camconv", f"{_DEPTH}/checkpoint_cc.ckpt", "1", "depth, CC."),
    _c(
        "abl1-depth-cc-aug",
        "monodepth-resnet18-camconv",
        f"{_DEPTH}/checkpoint_cc_aug.ckpt",
        "1",
        "depth, Aug. + CC.",
    ),
    _c("abl1-sf-base", "selfmonosf", f"{_AUG}/checkpoint_base.ckpt", "1", "scene flow, no Aug., no CC."),
    _c("abl1-sf-aug", "selfmonosf", FULL_MODEL_KITTI, "1", "scene flow, Aug. (the full model)"),
    _c("abl1-sf-cc", "selfmonosf-camconv", f"{_AUG}/checkpoint_cc.ckpt", "1", "scene flow, CC."),
    _c(
        "abl1-sf-cc-aug",
        "selfmonosf-camconv",
        f"{_AUG}/checkpoint_cc_aug.ckpt",
        "1",
        "scene flow, Aug. + CC.",
    ),
    # Table 2: proxy-loss components (all with augmentation).
    _c("abl2-loss-basic", "selfmonosf", f"{_LOSS}/checkpoint_basic.ckpt", "2", "Basic"),
    _c("abl2-loss-occ", "selfmonosf", f"{_LOSS}/checkpoint_wo_3dpts.ckpt", "2", "Occ. (without 3D points)"),
    _c("abl2-loss-3dpts", "selfmonosf", f"{_LOSS}/checkpoint_wo_occ.ckpt", "2", "3D points (without Occ.)"),
    _c("abl2-loss-full", "selfmonosf", FULL_MODEL_KITTI, "2", "Occ. + 3D points (the full model)"),
    # Table 3: single vs separate decoders, and the single-task baselines.
    _c(
        "abl3-depth-only",
        "selfmonosf-disp-only",
        f"{_SPLIT}/checkpoint_only_disp.ckpt",
        "3",
        "Monocular depth only",
    ),
    _c(
        "abl3-flow-only",
        "selfmonosf-flow-only",
        f"{_SPLIT}/checkpoint_only_flow.ckpt",
        "3",
        "Optical flow only",
    ),
    _c(
        "abl3-separate-decoders",
        "selfmonosf-split-last5",
        f"{_SPLIT}/checkpoint_split_last5.ckpt",
        "3",
        "Scene flow w/ separate decoders",
    ),
    _c("abl3-single-decoder", "selfmonosf", FULL_MODEL_KITTI, "3", "Scene flow w/ a single decoder"),
    # Supplementary Table 9: gradually splitting the decoder.
    _c("abl9-single-decoder", "selfmonosf", FULL_MODEL_KITTI, "9", "Single decoder"),
    _c(
        "abl9-split-context",
        "selfmonosf-split-context",
        f"{_SPLIT}/checkpoint_split_cont.ckpt",
        "9",
        "Splitting the context network",
    ),
    *(
        _c(
            f"abl9-split-last{k}",
            f"selfmonosf-split-last{k}",
            f"{_SPLIT}/checkpoint_split_last{k}.ckpt",
            "9",
            row,
        )
        for k, row in (
            (1, "Splitting at the last layer"),
            (2, "Splitting at the 2nd-to-last layer"),
            (3, "Splitting at the 3rd-to-last layer"),
            (4, "Splitting at the 4th-to-last layer"),
            (5, "Splitting into two separate decoders"),
        )
    ),
)


def configurations() -> dict[str, Configuration]:
    """Every configuration by name."""
    return {c.name: c for c in CONFIGURATIONS}


def get_configuration(name: str) -> Configuration:
    """The configuration ``name``; InputError listing the known names otherwise."""
    known = configurations()
    if name not in known:
        raise InputError(f"unknown configuration {name!r} (known: {', '.join(sorted(known))})")
    return known[name]
