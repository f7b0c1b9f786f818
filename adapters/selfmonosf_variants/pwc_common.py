"""Small pieces every coarse-to-fine variant shares with the main model's ``run_pwc``."""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F

from adapters.selfmonosf.correlation import correlation
from adapters.selfmonosf.layers import LRELU_SLOPE
from adapters.selfmonosf.network import resize_as


def cost_volume(f1: torch.Tensor, f2: torch.Tensor) -> torch.Tensor:
    """LeakyReLU(0.1) of the 81-channel correlation of f1 with f2, as every decoder reads it."""
    return F.leaky_relu(correlation(f1, f2), LRELU_SLOPE)


def finest_first(
    estimates: dict[str, list[torch.Tensor]], pyramid: list[torch.Tensor], input_size: Sequence[int]
) -> dict[str, list[torch.Tensor]]:
    """Reverse per-level estimates (coarsest first) and resize estimate i, bilinearly with align_corners=True
    and without value scaling, to the size of entry i of the finest-first pyramid [image, 1/2, 1/4, ...]."""
    sizes = [(int(input_size[0]), int(input_size[1]))] + [
        (int(f.shape[2]), int(f.shape[3])) for f in pyramid[::-1]
    ]
    return {
        name: [resize_as(v, *sizes[i]) for i, v in enumerate(values[::-1])]
        for name, values in estimates.items()
    }
