"""The cost volume of Self-Mono-SF (the official CUDA ``correlation_package``) in pure PyTorch.

The model uses pad 4, kernel 1, max displacement 4, strides 1 (ARCHITECTURE.md section 5). Output channel
``(dy + 4) * 9 + (dx + 4)`` at pixel (y, x) holds

    corr[dy, dx](y, x) = (1 / C) * sum_c f1[c, y, x] * f2[c, y + dy, x + dx],   dy, dx in -4..4,

with f2 zero outside the image. The layer has no activation (the model applies LeakyReLU afterwards).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

MAX_DISPLACEMENT = 4


def correlation(f1: torch.Tensor, f2: torch.Tensor, max_displacement: int = MAX_DISPLACEMENT) -> torch.Tensor:
    """B x (2r+1)^2 x H x W cost volume of two B x C x H x W feature maps (r = ``max_displacement``).

    For each vertical offset dy, the rows y + dy of the zero-padded f2 are viewed as the 2r+1 horizontal
    shifts at once (``unfold``, no copy), multiplied with f1 and summed over channels. The TorchScript ONNX
    exporter cannot export that ``unfold``, so during an export :func:`correlation_by_slices` (the same
    products and sums, one displacement at a time) is traced instead.
    """
    _check(f1, f2)
    if torch.onnx.is_in_onnx_export():
        return correlation_by_slices(f1, f2, max_displacement)
    r = max_displacement
    _, channels, h, w = f1.shape
    padded = F.pad(f2, (r, r, r, r))
    rows = []
    for dy in range(2 * r + 1):
        shifts = padded[:, :, dy : dy + h].unfold(
            3, w, 1
        )  # B x C x H x (2r+1) x W; [..., dx, x] = f2 at x + dx - r
        rows.append((f1.unsqueeze(3) * shifts).sum(dim=1).permute(0, 2, 1, 3))  # B x (2r+1) x H x W
    return torch.cat(rows, dim=1) / channels


def correlation_by_slices(
    f1: torch.Tensor, f2: torch.Tensor, max_displacement: int = MAX_DISPLACEMENT
) -> torch.Tensor:
    """:func:`correlation` as (2r+1)^2 slice-multiply-sum steps over the zero-padded f2 (exports to ONNX)."""
    _check(f1, f2)
    r = max_displacement
    _, channels, h, w = f1.shape
    padded = F.pad(f2, (r, r, r, r))
    costs = [
        (f1 * padded[:, :, dy : dy + h, dx : dx + w]).sum(dim=1, keepdim=True)
        for dy in range(2 * r + 1)
        for dx in range(2 * r + 1)
    ]
    return torch.cat(costs, dim=1) / channels


def _check(f1: torch.Tensor, f2: torch.Tensor) -> None:
    if f1.shape != f2.shape or f1.dim() != 4:
        raise ValueError(
            f"correlation expects two equal B x C x H x W maps, got {tuple(f1.shape)} and {tuple(f2.shape)}"
        )
