"""Exporting one Self-Mono-SF network pass to ONNX.

The graph is one ``run_pwc`` pass at the fixed network size 1 x 3 x 256 x 832: inputs ``image_t``,
``image_t1`` (RGB / 255, already resized) and ``k_t``, ``k_t1`` (1 x 3 x 3, K scaled to 256 x 832); outputs
``flow_f_<i>``, ``flow_b_<i>``, ``disp_l1_<i>``, ``disp_l2_<i>`` for i = 0..4 (finest first). The test-time
forward runs it twice (normal and mirrored inputs) and blends the passes in PyTorch
(:func:`monosf.adapters.selfmonosf.network.two_pass_forward`), so the post-processing code is shared by both backends
and the graph is half the size of a two-pass export.

torch 2.13's default exporter (``dynamo=True``) needs ``onnxscript``, which is not a dependency here; the
TorchScript exporter (``dynamo=False``, opset 17: GridSample needs >= 16) needs only ``onnx``. The warp-mask
threshold is a constant of the graph; it and the checkpoint hash are stored as model metadata.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import torch
from monosf.adapters.selfmonosf.network import NUM_LEVELS, QUANTITIES, MonoSceneFlow
from monosf.adapters.selfmonosf.pipeline import NETWORK_HEIGHT, NETWORK_WIDTH
from torch import nn

OPSET = 17
INPUT_NAMES = ("image_t", "image_t1", "k_t", "k_t1")
OUTPUT_NAMES = tuple(f"{name}_{i}" for name in QUANTITIES for i in range(NUM_LEVELS))
GRAPH_KIND = "selfmonosf-run-pwc-1x3x256x832"
META_KIND = "monosf.graph"
META_CHECKPOINT = "monosf.checkpoint_sha256"
META_THRESHOLD = "monosf.warp_mask_threshold"


class _OnePass(nn.Module):
    """``run_pwc`` with its output dict flattened in :data:`OUTPUT_NAMES` order (ONNX needs a tuple)."""

    def __init__(self, network: MonoSceneFlow) -> None:
        super().__init__()
        self.network = network

    def forward(self, image_t, image_t1, k_t, k_t1) -> tuple[torch.Tensor, ...]:
        outputs = self.network.run_pwc(image_t, image_t1, k_t, k_t1)
        return tuple(value for name in QUANTITIES for value in outputs[name])


def example_inputs() -> tuple[torch.Tensor, ...]:
    """Inputs of the traced shapes: two mid-grey images and a KITTI-like K at 256 x 832."""
    image = torch.full((1, 3, NETWORK_HEIGHT, NETWORK_WIDTH), 0.5)
    k = torch.tensor([[[480.0, 0.0, 410.0], [0.0, 490.0, 120.0], [0.0, 0.0, 1.0]]])
    return image, image.clone(), k, k.clone()


def is_suite_export(path: str | os.PathLike) -> bool:
    """Whether ``path`` is an ONNX model this module wrote (its metadata names :data:`GRAPH_KIND`): what
    ``monosf export-onnx`` may replace. The metadata is the marker, so no sidecar file is needed."""
    import onnx

    try:
        model = onnx.load(os.fspath(path), load_external_data=False)
    except Exception:  # noqa: BLE001 - any file onnx cannot parse is not ours
        return False
    return any(p.key == META_KIND and p.value == GRAPH_KIND for p in model.metadata_props)


def export_onnx(network: MonoSceneFlow, out_path: str | os.PathLike, checkpoint_sha256: str) -> Path:
    """Write ``network``'s single pass as an ONNX file with the metadata above; returns the path."""
    import onnx

    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    network = network.eval()
    threads = torch.get_num_threads()
    # Tracing executes ~4,000 small ops; with several threads their synchronisation costs more than it saves
    # (measured under load: 49 s with 2 threads, 21 s with 1).
    torch.set_num_threads(1)
    try:
        _trace_to_file(network, out_path)
    finally:
        torch.set_num_threads(threads)
    model = onnx.load(str(out_path))
    for key, value in (
        (META_KIND, GRAPH_KIND),
        (META_CHECKPOINT, checkpoint_sha256),
        (META_THRESHOLD, repr(network.mask_threshold)),
    ):
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(model, str(out_path))
    return out_path


def _trace_to_file(network: MonoSceneFlow, out_path: Path) -> None:
    with torch.no_grad(), warnings.catch_warnings():
        # The tracer warns about every Python int taken from a shape; the shapes are fixed on purpose.
        warnings.simplefilter("ignore")
        torch.onnx.export(
            _OnePass(network),
            example_inputs(),
            str(out_path),
            dynamo=False,
            opset_version=OPSET,
            input_names=list(INPUT_NAMES),
            output_names=list(OUTPUT_NAMES),
            do_constant_folding=True,
        )
