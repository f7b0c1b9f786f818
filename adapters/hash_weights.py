"""Deterministic "hash weights" for a state-dict layout, as defined by the reference fixtures.

The golden outputs of the official model variants (``reference/selfmonosf/variants/``) were computed with
weights regenerated from each variant's ``manifest.tsv`` (key, shape, dtype) alone, so no weights need to
be shipped. For a key ``K`` (without the ``_model.`` prefix) of shape ``S`` with ``n = prod(S)`` values:

* ``seed = crc32(K)`` and ``u_i = (splitmix64(seed * G + i) >> 11) * 2**-53`` for ``i = 0..n-1``,
  in wrapping uint64 arithmetic with ``G = 0x9E3779B97F4A7C15``; ``s = 2u - 1``;
* the value, computed in float64 and cast once to float32 (C order), is the first rule that matches:
  ``num_batches_tracked`` -> int64 zeros; ``running_var`` -> ``0.5 + u``; ``running_mean`` -> ``0.1 s``;
  rank >= 2 -> ``s * sqrt(6 / prod(S[1:]))``; rank 1 and ``.weight`` -> ``1 + 0.1 s``; otherwise ``0.1 s``.

:func:`write_hash_checkpoint` stores them in the official checkpoint layout
(``{'epoch': 0, 'state_dict': {'_model.' + K: tensor}}``) so tests load them through the same path as
real checkpoints. This module lives in the package (not under tests/) because every model adapter's
parity test, and anyone checking a port against the fixtures, needs the same generator.
"""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import numpy as np
from monosf.metrics.errors import InputError

GOLDEN_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)
CHECKPOINT_PREFIX = "_model."


def splitmix64(x: np.ndarray) -> np.ndarray:
    """SplitMix64 finaliser on uint64 values (wrapping mod 2**64).

    x += G; z = (x ^ (x >> 30)) * M1; z = (z ^ (z >> 27)) * M2; return z ^ (z >> 31).
    """
    x = np.asarray(x, dtype=np.uint64)
    with np.errstate(over="ignore"):
        z = x + GOLDEN_GAMMA
        z = (z ^ (z >> np.uint64(30))) * _MIX1
        z = (z ^ (z >> np.uint64(27))) * _MIX2
    return z ^ (z >> np.uint64(31))


def uniform_stream(key: str, n: int) -> np.ndarray:
    """``n`` float64 values in [0, 1): the top 53 bits of splitmix64(crc32(key) * G + i), i = 0..n-1."""
    seed = np.uint64(zlib.crc32(key.encode("utf-8")))
    with np.errstate(over="ignore"):
        counters = seed * GOLDEN_GAMMA + np.arange(n, dtype=np.uint64)
    return (splitmix64(counters) >> np.uint64(11)).astype(np.float64) * 2.0**-53


def hash_tensor(key: str, shape: tuple[int, ...]) -> np.ndarray:
    """The hash value of one state-dict entry (rules in the module docstring)."""
    shape = tuple(int(d) for d in shape)
    if key.endswith("num_batches_tracked"):
        return np.zeros(shape, dtype=np.int64)
    n = int(np.prod(shape, dtype=np.int64))
    u = uniform_stream(key, n)
    s = 2.0 * u - 1.0
    if key.endswith("running_var"):
        values = 0.5 + u
    elif key.endswith("running_mean"):
        values = 0.1 * s
    elif len(shape) >= 2:
        values = s * np.sqrt(6.0 / float(np.prod(shape[1:], dtype=np.int64)))
    elif len(shape) == 1 and key.endswith(".weight"):
        values = 1.0 + 0.1 * s
    else:
        values = 0.1 * s
    return values.astype(np.float32).reshape(shape)


def read_manifest(path: str | os.PathLike) -> list[tuple[str, tuple[int, ...], str]]:
    """(key, shape, dtype) rows of a fixture ``manifest.tsv``; shape ``scalar`` is ``()``, ``AxB`` is (A, B)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: manifest not found")
    rows = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip() or line.startswith("#"):
            continue
        fields = line.split("\t")
        if len(fields) != 3:
            raise InputError(f"{path}: line {number} has {len(fields)} tab-separated fields, expected 3")
        key, shape_text, dtype = fields
        try:
            shape = () if shape_text == "scalar" else tuple(int(d) for d in shape_text.split("x"))
        except ValueError:
            raise InputError(f"{path}: line {number}: bad shape {shape_text!r}") from None
        rows.append((key, shape, dtype))
    if not rows:
        raise InputError(f"{path}: no entries")
    return rows


def hash_state_dict(layout: list[tuple[str, tuple[int, ...]]] | list[tuple[str, tuple[int, ...], str]]):
    """A torch state dict (keys without prefix) of hash weights for ``(key, shape[, dtype])`` rows."""
    import torch

    state = {}
    for row in layout:
        key, shape = row[0], row[1]
        value = hash_tensor(key, shape)
        if len(row) > 2 and np.dtype(row[2]) != value.dtype:
            raise InputError(f"{key}: manifest dtype {row[2]} but the hash rule gives {value.dtype}")
        state[key] = torch.from_numpy(value)
    return state


def write_hash_checkpoint(layout, path: str | os.PathLike) -> Path:
    """Write hash weights for ``layout`` as an official-layout ``.ckpt``: {'epoch': 0, 'state_dict': {'_model.' + K}}."""
    import torch

    path = Path(path)
    state = {CHECKPOINT_PREFIX + key: value for key, value in hash_state_dict(layout).items()}
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"epoch": 0, "state_dict": state}, path)
    return path
