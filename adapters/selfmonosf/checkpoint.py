"""Loading official Self-Mono-SF checkpoints with a strict key and shape check.

Accepted layouts: the official ``CheckpointSaver`` file ``{'epoch': int, 'state_dict': {...}, <metrics>}``
whose keys carry the ``_model.`` prefix of ``ModelAndLoss``, or a bare state dict (with or without the
prefix). Files are read with ``torch.load(weights_only=True)``, so no code in a checkpoint is executed, and
only after :func:`monosf.adapters.io.checkpoint_files.read_verified` has checked them (zip CRC-32s, the official size
and sha256 where the registry knows them): every model adapter loads its weights through this module.
"""

from __future__ import annotations

import io
import os
from collections.abc import Mapping
from dataclasses import dataclass

import torch
from monosf.adapters.io.checkpoint_files import read_verified
from monosf.metrics.errors import InputError
from torch import nn

MODEL_PREFIX = "_model."


@dataclass(frozen=True)
class CheckpointInfo:
    """What was loaded: the file, its sha256, the layout and the stored epoch (None for a bare state dict)."""

    path: str
    sha256: str
    layout: str  # "official" or "bare"
    epoch: int | None

    def as_dict(self) -> dict:
        return {"path": self.path, "sha256": self.sha256, "layout": self.layout, "epoch": self.epoch}


@dataclass(frozen=True)
class StoredState:
    """A checkpoint's tensors with the ``_model.`` prefix removed, and how the file stored them."""

    tensors: dict[str, torch.Tensor]
    layout: str
    epoch: int | None
    file_keys: dict[str, str]  # stripped key -> key as spelled in the file
    sha256: str = ""  # of the file's bytes that were checked and loaded


def read_state_dict(
    path: str | os.PathLike, known: Mapping[str, tuple[int, str]] | None = None
) -> StoredState:
    """The tensors of a checkpoint file (official or bare layout), keys without the ``_model.`` prefix.

    ``known``: official name -> (size, sha256) records to check the file against (default: the registry's).
    """
    verified = read_verified(path, known)
    path = verified.path
    try:
        data = torch.load(io.BytesIO(verified.data), map_location="cpu", weights_only=True)
    except Exception as error:  # truncated zip, bad pickle, non-weights content: all mean "not a checkpoint"
        reason = str(error).splitlines()[0] if str(error) else error.__class__.__name__
        raise InputError(f"{path}: not a readable PyTorch checkpoint ({reason[:200]})") from None
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a dict checkpoint, found {type(data).__name__}")
    if "state_dict" in data:
        state, layout = data["state_dict"], "official"
        epoch = data.get("epoch")
        epoch = int(epoch) if isinstance(epoch, int) else None
    else:
        state, layout, epoch = data, "bare", None
    if not isinstance(state, dict):
        raise InputError(f"{path}: 'state_dict' is a {type(state).__name__}, expected a dict of tensors")
    stripped, file_keys = {}, {}
    for key, value in state.items():
        if not isinstance(value, torch.Tensor):
            raise InputError(f"{path}: entry {key!r} is a {type(value).__name__}, not a tensor")
        key = str(key)
        name = key[len(MODEL_PREFIX) :] if key.startswith(MODEL_PREFIX) else key
        stripped[name], file_keys[name] = value, key
    return StoredState(stripped, layout, epoch, file_keys, verified.sha256)


def check_state_dict(stored: StoredState, model: nn.Module, path: str | os.PathLike) -> None:
    """Raise InputError unless the keys and shapes equal the model's exactly.

    The message names the first missing key, the first unexpected key (as spelled in the file) and the
    first mis-shaped key, in the model's key order, with how many more of each kind there are.
    """
    expected = model.state_dict()
    state = stored.tensors
    prefix = MODEL_PREFIX if any(k.startswith(MODEL_PREFIX) for k in stored.file_keys.values()) else ""
    missing = [f"{prefix}{key}" for key in expected if key not in state]
    unexpected = [stored.file_keys[key] for key in state if key not in expected]
    misshaped = [
        f"{stored.file_keys[key]} has shape {_shape(state[key])}, expected {_shape(tensor)}"
        for key, tensor in expected.items()
        if key in state and tuple(state[key].shape) != tuple(tensor.shape)
    ]
    problems = []
    for kind, items in (("missing key", missing), ("unexpected key", unexpected), ("key", misshaped)):
        if items:
            more = f" (and {len(items) - 1} more)" if len(items) > 1 else ""
            problems.append(f"{kind} {items[0]}{more}")
    if problems:
        raise InputError(f"{path}: checkpoint does not fit {type(model).__name__}: {'; '.join(problems)}")


def _shape(tensor: torch.Tensor) -> str:
    return "x".join(map(str, tensor.shape)) or "scalar"


def load_checkpoint(
    model: nn.Module, path: str | os.PathLike, known: Mapping[str, tuple[int, str]] | None = None
) -> CheckpointInfo:
    """Load ``path`` into ``model`` after the file checks and the strict key check; returns its provenance."""
    stored = read_state_dict(path, known)
    check_state_dict(stored, model, path)
    model.load_state_dict(stored.tensors, strict=True)
    return CheckpointInfo(str(path), stored.sha256, stored.layout, stored.epoch)


def save_official(model: nn.Module, path: str | os.PathLike, epoch: int = 0) -> None:
    """Write ``model`` in the official layout ``{'epoch', 'state_dict'}`` with the ``_model.`` prefix."""
    state = {MODEL_PREFIX + key: value.detach().clone() for key, value in model.state_dict().items()}
    torch.save({"epoch": epoch, "state_dict": state}, path)
