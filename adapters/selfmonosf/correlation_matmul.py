"""The 81-channel cost volume as batched matrix products over width tiles (the CPU-fast formulation).

Same quantity as :func:`monosf.adapters.selfmonosf.correlation.correlation`:

    corr[dy, dx](y, x) = (1 / C) * sum_c f1[c, y, x] * f2[c, y + dy, x + dx],   dy, dx in -r..r,

with f2 zero outside the image; output channel ``(dy + r) * (2r + 1) + (dx + r)``.

Instead of (2r+1)^2 multiply-and-reduce passes over the whole maps, the width is cut into tiles of T
columns. For a tile of f1 (T x C, channels innermost) and the T + 2r columns of row y + dy of f2 that its
displacements can reach (C x (T + 2r)), one T x (T + 2r) matrix product yields every dot product of the
tile with that row window; the wanted ones are its 2r + 1 diagonals, ``M[t, t + dx + r]``. One batched
matmul per dy covers all rows and tiles (batch = H x B x W / T), so the whole volume costs 2r + 1 BLAS
calls, computing (T + 2r) / (2r + 1) times the strictly needed products (2.3x for T = 13) at matmul speed.
The f2 tiles are materialised once (``unfold`` + copy, (T + 2r) / T times f2) and sliced per dy without
copies; the diagonals are read through a strided view and written, divided by C, into the output.

The result is a B x (2r+1)^2 x H x W tensor whose memory is laid out H, B, W, channel (channels innermost,
like channels-last): the decoder's concatenation reads it at full speed. Sums run in a different order than
the reference, so results agree to float rounding (about 1e-7 relative in fp32), not bit for bit.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from monosf.adapters.selfmonosf.correlation import MAX_DISPLACEMENT


def tile_width(width: int, dtype: torch.dtype = torch.float32) -> int:
    """Tile width T: in bf16, 26 where it divides ``width``; otherwise the largest divisor of ``width`` in 8..13
    (no padding needed), else 13 (width padded).

    Larger tiles mean fewer, larger matmuls but more wasted products ((T + 2r) / (2r + 1)); around 13 the two
    balance in fp32 (measured at 64 x 208: T = 13 beats 8, 16 and 26). bf16's AMX products favour the larger
    tile: T = 26 made the whole bf16 forward 1-2 % faster (interleaved A/B, three runs), and fp32 8-16 % slower.
    KITTI's 832-px network width gives level widths 13 * 2^k, so T = 13 (bf16: 26 down to the 26-px level)
    everywhere there.
    """
    if dtype == torch.bfloat16 and width % 26 == 0:
        return 26
    for tile in range(13, 7, -1):
        if width % tile == 0:
            return tile
    return min(13, width)


def correlation_matmul(
    f1: torch.Tensor,
    f2: torch.Tensor,
    max_displacement: int = MAX_DISPLACEMENT,
    tile: int | None = None,
    f2_order: Sequence[int] | None = None,
) -> torch.Tensor:
    """B x (2r+1)^2 x H x W cost volume of two B x C x H x W maps (any memory format, float dtype).

    ``f2_order``: sample s is correlated with ``f2[f2_order[s]]`` (default: ``f2[s]``). ``f2`` may have another
    float dtype than ``f1``; it is converted to ``f1.dtype``. Both happen in the one copy that pads ``f2``, so a
    reordered or converted partner costs no extra pass.
    """
    if f1.dim() != 4 or f2.dim() != 4 or f1.shape[1:] != f2.shape[1:]:
        raise ValueError(
            f"correlation expects two B x C x H x W maps of equal C, H, W, got {tuple(f1.shape)} and {tuple(f2.shape)}"
        )
    r = max_displacement
    window = 2 * r + 1
    batch, channels, height, width = f1.shape
    order = list(range(batch)) if f2_order is None else list(f2_order)
    if len(order) != batch or not all(0 <= s < f2.shape[0] for s in order):
        raise ValueError(f"f2_order {f2_order} does not pick {batch} of the {f2.shape[0]} samples of f2")
    tile = tile or tile_width(width, f1.dtype)
    padded_width = -(-width // tile) * tile
    tiles = padded_width // tile
    # f1 as H x B x W' x C (channels innermost), viewed as tiles: H x B x tiles x T x C
    a = f1.permute(2, 0, 3, 1)
    if padded_width != width:
        a = F.pad(a, (0, 0, 0, padded_width - width))
    a = a.contiguous().view(height, batch, tiles, tile, channels)
    reach = _partner_reach(f2, order, f1.dtype, r, tile, padded_width)
    out = torch.empty(height, batch, padded_width, window, window, dtype=f1.dtype, device=f1.device)
    out_tiles = out.view(height, batch, tiles, tile, window, window)
    for dy in range(window):
        products = torch.matmul(a, reach[dy : dy + height])  # H x B x tiles x T x (T + 2r)
        s = products.stride()
        diagonals = products.as_strided(  # [..., t, dx] = products[..., t, t + dx]
            (height, batch, tiles, tile, window),
            (s[0], s[1], s[2], s[3] + s[4], s[4]),
            products.storage_offset(),
        )
        torch.div(diagonals, channels, out=out_tiles[:, :, :, :, dy, :])
    volume = out.view(height, batch, padded_width, window * window)[:, :, :width]
    return volume.permute(1, 3, 0, 2)


def _partner_reach(
    f2: torch.Tensor, order: list[int], dtype: torch.dtype, r: int, tile: int, padded_width: int
) -> torch.Tensor:
    """Every tile's reach in f2, H+2r x B x tiles x C x (T+2r): f2[order] zero-padded by r (and the tile padding).

    The padded copy is stored in f2's own layout (channels innermost for a channels-last f2, NCHW for the warp's
    output), so copying into it never transposes; the one transposition is the final copy, whose innermost
    runs of T+2r columns are contiguous for an NCHW source (1.6x faster at 64 x 208 in bf16 than transposing
    the NCHW map channels-innermost first).
    """
    _, channels, height, width = f2.shape
    size = (len(order), channels, height + 2 * r, padded_width + 2 * r)
    if f2.stride(1) == 1 and channels > 1:  # channels innermost: stored as H+2r x B x W'+2r x C
        padded = torch.empty(size[2], size[0], size[3], size[1], dtype=dtype, device=f2.device).permute(
            1, 3, 0, 2
        )
    else:
        padded = torch.empty(size, dtype=dtype, device=f2.device)
    rows = slice(r, r + height)
    for border in (
        padded[:, :, :r],
        padded[:, :, r + height :],
        padded[:, :, rows, :r],
        padded[:, :, rows, r + width :],
    ):
        border.zero_()
    for s, source in enumerate(order):
        padded[s, :, rows, r : r + width].copy_(f2[source])
    return padded.unfold(3, tile + 2 * r, tile).permute(2, 0, 3, 1, 4).contiguous()
