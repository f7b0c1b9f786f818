"""The official two-pass test-time forward for any set of estimated quantities.

The variants estimate different things (scene flow and disparity, or disparity only), so this is the main
model's flip post-processing (:mod:`adapters.selfmonosf.postprocess`) applied to whatever ``run_pwc``
returns: a normal pass, a pass on both frames mirrored with the flipped intrinsics, then per quantity and
scale ``<name>_pp = border_blend(normal, unflip(flipped))``. Scene flows (names starting with ``flow``)
are un-flipped by mirroring and negating X; disparities by mirroring.
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from adapters.selfmonosf import postprocess

RunPwc = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor], dict[str, list[torch.Tensor]]]


def unflip(name: str, value: torch.Tensor) -> torch.Tensor:
    """Mirror an estimate of the flipped pass back: scene flow (``flow*``) also negates X."""
    if name.startswith("flow"):
        return postprocess.unflip_scene_flow(value)
    return postprocess.unflip_disparity(value)


def two_pass_forward(
    run_pwc: RunPwc,
    image_t: torch.Tensor,
    image_t1: torch.Tensor,
    k_t: torch.Tensor,
    k_t1: torch.Tensor,
    k_t_flip: torch.Tensor,
    k_t1_flip: torch.Tensor,
) -> dict[str, list[torch.Tensor]]:
    """The normal-pass lists of ``run_pwc`` plus a ``<name>_pp`` list for each of them."""
    normal = run_pwc(image_t, image_t1, k_t, k_t1)
    flipped = run_pwc(torch.flip(image_t, dims=[3]), torch.flip(image_t1, dims=[3]), k_t_flip, k_t1_flip)
    outputs = dict(normal)
    for name, values in normal.items():
        outputs[f"{name}_pp"] = [
            postprocess.border_blend(n, unflip(name, f)) for n, f in zip(values, flipped[name], strict=True)
        ]
    return outputs
