"""The Self-Mono-SF network (official ``MonoSceneFlow``): coarse-to-fine loop and two-pass test-time forward.

See ARCHITECTURE.md sections 3 and 6. Levels l = 0..4 use the 256, 192, 128, 96 and 64 channel features
(1/64 ... 1/4 of the input). Every level runs the forward direction (t -> t+1, disparity of t) and the
backward direction (t+1 -> t, disparity of t+1) with shared weights. Output lists are finest first,
each estimate bilinearly upsampled x4 (align_corners=True): 256x832, 128x416, 64x208, 32x104, 16x52.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
import torch.nn.functional as F
from torch import nn

from adapters.selfmonosf import postprocess
from adapters.selfmonosf.correlation import correlation
from adapters.selfmonosf.layers import (
    DISP_SCALE,
    LRELU_SLOPE,
    PYRAMID_CHANNELS,
    ContextNetwork,
    FeaturePyramid,
    SceneFlowDecoder,
    UpConv,
)
from adapters.selfmonosf.warping import OFFICIAL_MASK_THRESHOLD, SceneFlowWarp

NUM_LEVELS = 5
CORRELATION_CHANNELS = 81
DECODER_FEATURE = 32
QUANTITIES = ("flow_f", "flow_b", "disp_l1", "disp_l2")

CorrelationFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def resize_as(x: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """Bilinear resize with align_corners=True (every resize of the official model)."""
    return F.interpolate(x, size=(height, width), mode="bilinear", align_corners=True)


class MonoSceneFlow(nn.Module):
    """The official network; ``state_dict()`` keys equal the checkpoint keys without the ``_model.`` prefix.

    ``correlation_fn`` maps two B x C x h x w maps to the B x 81 x h x w cost volume (swappable for a faster
    implementation); ``mask_threshold`` is the warping layer's validity threshold (official: 1.0).
    """

    def __init__(
        self,
        mask_threshold: float = OFFICIAL_MASK_THRESHOLD,
        correlation_fn: CorrelationFn = correlation,
    ) -> None:
        super().__init__()
        self.correlation_fn = correlation_fn
        self.feature_pyramid_extractor = FeaturePyramid(PYRAMID_CHANNELS)
        self.warping_layer_sf = SceneFlowWarp(mask_threshold)
        level_channels = PYRAMID_CHANNELS[::-1][:NUM_LEVELS]  # 256, 192, 128, 96, 64
        self.flow_estimators = nn.ModuleList()
        self.upconv_layers = nn.ModuleList()
        for level, channels in enumerate(level_channels):
            extra = 0 if level == 0 else DECODER_FEATURE + 3 + 1
            self.flow_estimators.append(SceneFlowDecoder(CORRELATION_CHANNELS + channels + extra))
            if level > 0:
                self.upconv_layers.append(UpConv(DECODER_FEATURE, DECODER_FEATURE))
        self.context_networks = ContextNetwork(DECODER_FEATURE + 3 + 1)

    @property
    def mask_threshold(self) -> float:
        return self.warping_layer_sf.mask_threshold

    def _cost(self, f1: torch.Tensor, f2_warped: torch.Tensor) -> torch.Tensor:
        return F.leaky_relu(self.correlation_fn(f1, f2_warped), LRELU_SLOPE)

    def run_pwc(
        self, image_t: torch.Tensor, image_t1: torch.Tensor, k_t: torch.Tensor, k_t1: torch.Tensor
    ) -> dict[str, list[torch.Tensor]]:
        """One network pass: ``flow_f``, ``flow_b``, ``disp_l1``, ``disp_l2``, five tensors each, finest first.

        Scene flow is residual over levels; the disparity head replaces the previous estimate (0.3 * sigmoid
        at levels 0-3, and at level 4 its raw logit goes to the context network, which outputs the final one).
        """
        input_size = (int(image_t.shape[2]), int(image_t.shape[3]))
        pyramid_t = self.feature_pyramid_extractor(image_t)
        pyramid_t1 = self.feature_pyramid_extractor(image_t1)
        estimates: dict[str, list[torch.Tensor]] = {name: [] for name in QUANTITIES}
        for level in range(NUM_LEVELS):
            x1, x2 = pyramid_t[level], pyramid_t1[level]
            h, w = int(x1.shape[2]), int(x1.shape[3])
            if level == 0:
                x1_in = torch.cat([self._cost(x1, x2), x1], dim=1)
                x2_in = torch.cat([self._cost(x2, x1), x2], dim=1)
                x1_out, flow_f, disp_l1 = self.flow_estimators[0](x1_in)
                x2_out, flow_b, disp_l2 = self.flow_estimators[0](x2_in)
            else:
                flow_f, flow_b = resize_as(flow_f, h, w), resize_as(flow_b, h, w)
                disp_l1, disp_l2 = resize_as(disp_l1, h, w), resize_as(disp_l2, h, w)
                upconv = self.upconv_layers[level - 1]
                x1_out, x2_out = upconv(x1_out), upconv(x2_out)
                x2_warp = self.warping_layer_sf(x2, flow_f, disp_l1, k_t, input_size)
                x1_warp = self.warping_layer_sf(x1, flow_b, disp_l2, k_t1, input_size)
                decoder = self.flow_estimators[level]
                x1_out, res_f, disp_l1 = decoder(
                    torch.cat([self._cost(x1, x2_warp), x1, x1_out, flow_f, disp_l1], 1)
                )
                x2_out, res_b, disp_l2 = decoder(
                    torch.cat([self._cost(x2, x1_warp), x2, x2_out, flow_b, disp_l2], 1)
                )
                flow_f, flow_b = flow_f + res_f, flow_b + res_b
            if level < NUM_LEVELS - 1:
                disp_l1 = torch.sigmoid(disp_l1) * DISP_SCALE
                disp_l2 = torch.sigmoid(disp_l2) * DISP_SCALE
            else:
                ctx_f, disp_l1 = self.context_networks(torch.cat([x1_out, flow_f, disp_l1], dim=1))
                ctx_b, disp_l2 = self.context_networks(torch.cat([x2_out, flow_b, disp_l2], dim=1))
                flow_f, flow_b = flow_f + ctx_f, flow_b + ctx_b
            for name, value in zip(QUANTITIES, (flow_f, flow_b, disp_l1, disp_l2), strict=True):
                estimates[name].append(value)
        # Finest first; estimate i is resized to the size of finest-first pyramid entry i (the image first).
        sizes = [input_size] + [(int(f.shape[2]), int(f.shape[3])) for f in pyramid_t[::-1]]
        return {
            name: [resize_as(value, *sizes[i]) for i, value in enumerate(values[::-1])]
            for name, values in estimates.items()
        }

    def forward(
        self,
        image_t: torch.Tensor,
        image_t1: torch.Tensor,
        k_t: torch.Tensor,
        k_t1: torch.Tensor,
        k_t_flip: torch.Tensor,
        k_t1_flip: torch.Tensor,
    ) -> dict[str, list[torch.Tensor]]:
        """The official test-time forward (see :func:`two_pass_forward`) with this network's passes."""
        return two_pass_forward(self.run_pwc, image_t, image_t1, k_t, k_t1, k_t_flip, k_t1_flip)


PassFn = Callable[[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor], dict[str, list[torch.Tensor]]]


def two_pass_forward(
    run_pass: PassFn,
    image_t: torch.Tensor,
    image_t1: torch.Tensor,
    k_t: torch.Tensor,
    k_t1: torch.Tensor,
    k_t_flip: torch.Tensor,
    k_t1_flip: torch.Tensor,
) -> dict[str, list[torch.Tensor]]:
    """A normal pass, a pass on both frames mirrored (with the flipped K), and the border blend of the two.

    ``run_pass`` is one network pass (:meth:`MonoSceneFlow.run_pwc` or an ONNX session computing it).
    Returns the normal-pass lists and the ``<name>_pp`` lists (ARCHITECTURE.md section 6).
    """
    normal = run_pass(image_t, image_t1, k_t, k_t1)
    flipped = run_pass(torch.flip(image_t, dims=[3]), torch.flip(image_t1, dims=[3]), k_t_flip, k_t1_flip)
    outputs = dict(normal)
    for name in normal:  # every quantity the pass estimates (ablation variants estimate subsets)
        unflip = postprocess.unflip_scene_flow if name.startswith("flow") else postprocess.unflip_disparity
        outputs[f"{name}_pp"] = [
            postprocess.border_blend(n, unflip(f)) for n, f in zip(normal[name], flipped[name], strict=True)
        ]
    return outputs
