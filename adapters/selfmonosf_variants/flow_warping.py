"""The 2-D optical-flow warping layer of the flow-only ablation (official ``WarpingLayer_Flow``).

Features x (B x C x h x w) are sampled at the base grid moved by the flow (pixels of this level):

    grid_u = linspace(-1, 1, w)[u] + flow_u * 2 / max(w - 1, 1)
    grid_v = linspace(-1, 1, h)[v] + flow_v * 2 / max(h - 1, 1)

with bilinear ``grid_sample``, zero padding and align_corners=True (the only behaviour of PyTorch 1.2,
which the official code was written for). As in the scene-flow warp, a pixel is kept only where an
all-ones map samples to >= ``mask_threshold``; the official code hard-codes 1.0, whose float32 rounding
cliff makes levels >= 1 depend on arithmetic order (see :mod:`monosf.adapters.selfmonosf.warping`).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from monosf.adapters.selfmonosf.warping import OFFICIAL_MASK_THRESHOLD
from torch import nn


def base_grid(batch: int, height: int, width: int, like: torch.Tensor) -> torch.Tensor:
    """B x 2 x h x w sampling grid of the unmoved pixels, linspace(-1, 1) along each axis."""
    grid_u = torch.linspace(-1.0, 1.0, width, dtype=like.dtype, device=like.device).view(1, 1, 1, width)
    grid_v = torch.linspace(-1.0, 1.0, height, dtype=like.dtype, device=like.device).view(1, 1, height, 1)
    return torch.cat([grid_u.expand(batch, 1, height, width), grid_v.expand(batch, 1, height, width)], dim=1)


def warp_by_flow(
    x: torch.Tensor, flow: torch.Tensor, mask_threshold: float = OFFICIAL_MASK_THRESHOLD
) -> torch.Tensor:
    """Backward-warp ``x`` by ``flow`` (B x 2 x h x w, pixels [u, v]); see the module docstring."""
    if x.dim() != 4 or flow.dim() != 4 or flow.shape[1] != 2 or flow.shape[2:] != x.shape[2:]:
        raise ValueError(
            f"warp_by_flow expects x B x C x h x w and flow B x 2 x h x w, got {tuple(x.shape)}, {tuple(flow.shape)}"
        )
    b, _, h, w = x.shape
    offset = torch.cat([flow[:, 0:1] * 2 / max(w - 1, 1), flow[:, 1:2] * 2 / max(h - 1, 1)], dim=1)
    grid = (base_grid(b, h, w, x) + offset).permute(0, 2, 3, 1)
    warped = F.grid_sample(x, grid, mode="bilinear", padding_mode="zeros", align_corners=True)
    coverage = F.grid_sample(
        torch.ones_like(x[:, 0:1]), grid, mode="bilinear", padding_mode="zeros", align_corners=True
    )
    return warped * (coverage >= mask_threshold).to(x.dtype)


class FlowWarp(nn.Module):
    """:func:`warp_by_flow` as a module with its mask threshold fixed at construction."""

    def __init__(self, mask_threshold: float = OFFICIAL_MASK_THRESHOLD) -> None:
        super().__init__()
        self.mask_threshold = float(mask_threshold)

    def forward(self, x: torch.Tensor, flow: torch.Tensor) -> torch.Tensor:
        return warp_by_flow(x, flow, self.mask_threshold)

    def extra_repr(self) -> str:
        return f"mask_threshold={self.mask_threshold}"
