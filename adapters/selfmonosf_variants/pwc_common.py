"""Small pieces every coarse-to-fine variant shares with the main model's ``run_pwc``."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from monosf.adapters.selfmonosf.correlation import correlation
from monosf.adapters.selfmonosf.layers import LRELU_SLOPE


def cost_volume(f1: torch.Tensor, f2: torch.Tensor) -> torch.Tensor:
    """LeakyReLU(0.1) of the 81-channel correlation of f1 with f2, as every decoder reads it."""
    return F.leaky_relu(correlation(f1, f2), LRELU_SLOPE)
