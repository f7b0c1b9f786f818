"""Running the exported Self-Mono-SF pass with onnxruntime (CPU), as a drop-in for ``MonoSceneFlow.run_pwc``."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch
from monosf.adapters.selfmonosf.network import NUM_LEVELS, QUANTITIES
from monosf.adapters.selfmonosf.onnx_export import (
    GRAPH_KIND,
    INPUT_NAMES,
    META_CHECKPOINT,
    META_KIND,
    META_THRESHOLD,
    OUTPUT_NAMES,
)
from monosf.metrics.errors import InputError


class OnnxPass:
    """One network pass in an onnxruntime session; ``threads`` sets ``intra_op_num_threads`` (None: ORT default)."""

    def __init__(self, path: str | os.PathLike, threads: int | None = None) -> None:
        import onnxruntime

        self.path = Path(path)
        if not self.path.is_file():
            raise InputError(f"{self.path}: ONNX model not found")
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = int(threads or 0)
        options.inter_op_num_threads = 1
        try:
            self.session = onnxruntime.InferenceSession(
                str(self.path), options, providers=["CPUExecutionProvider"]
            )
        except Exception as error:  # onnxruntime raises its own exception types for unreadable models
            raise InputError(
                f"{self.path}: not a loadable ONNX model ({str(error).splitlines()[0][:200]})"
            ) from None
        self.metadata = dict(self.session.get_modelmeta().custom_metadata_map)
        inputs = tuple(i.name for i in self.session.get_inputs())
        outputs = tuple(o.name for o in self.session.get_outputs())
        if self.metadata.get(META_KIND) != GRAPH_KIND or inputs != INPUT_NAMES or outputs != OUTPUT_NAMES:
            raise InputError(
                f"{self.path}: not a Self-Mono-SF export of `monosf export-onnx` (graph {self.metadata.get(META_KIND)!r})"
            )

    @property
    def checkpoint_sha256(self) -> str | None:
        return self.metadata.get(META_CHECKPOINT)

    @property
    def mask_threshold(self) -> float | None:
        value = self.metadata.get(META_THRESHOLD)
        return float(value) if value is not None else None

    def __call__(self, image_t, image_t1, k_t, k_t1) -> dict[str, list[torch.Tensor]]:
        """The same dict as ``run_pwc``: four lists of five tensors, finest first."""
        feeds = {
            name: np.ascontiguousarray(value.detach().cpu().numpy(), dtype=np.float32)
            for name, value in zip(INPUT_NAMES, (image_t, image_t1, k_t, k_t1), strict=True)
        }
        arrays = dict(zip(OUTPUT_NAMES, self.session.run(list(OUTPUT_NAMES), feeds), strict=True))
        return {
            name: [torch.from_numpy(arrays[f"{name}_{i}"]) for i in range(NUM_LEVELS)] for name in QUANTITIES
        }
