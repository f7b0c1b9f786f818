"""``MonoSceneFlow_Split_Cont`` (official ``SceneFlow_pwcnet_split_base``): separate context networks.

ARCHITECTURE.md section 9 / supplementary Fig. 6b. The main model's joint decoders, upconvs and warping,
but the single context network is replaced by two dilated stacks (89-89-89-67-44-22, dilations
1-2-4-8-16-1), one on [decoder feature, scene flow] (35 ch) ending in a linear 3-ch residual, one on
[decoder feature, raw disparity logit of level 4] (33 ch) ending in a linear 1-ch head and a sigmoid.
The final disparity is that sigmoid **without** the x0.3 factor (as released); levels 0-3 keep 0.3 * sigmoid.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from adapters.selfmonosf.layers import (
    CONTEXT_DILATIONS,
    DISP_SCALE,
    PYRAMID_CHANNELS,
    FeaturePyramid,
    SceneFlowDecoder,
    UpConv,
    conv,
    conv_stack,
)
from adapters.selfmonosf.network import (
    CORRELATION_CHANNELS,
    DECODER_FEATURE,
    NUM_LEVELS,
    QUANTITIES,
    resize_as,
    two_pass_forward,
)
from adapters.selfmonosf.warping import OFFICIAL_MASK_THRESHOLD, SceneFlowWarp
from adapters.selfmonosf_variants.pwc_common import cost_volume, finest_first

SPLIT_BASE_CONTEXT_CHANNELS = (89, 89, 89, 67, 44, 22)


class SeparateContextNetworks(nn.Module):
    """Two dilated conv stacks: ``convs_sf`` -> 3-ch linear residual, ``convs_dp`` -> 1-ch linear, sigmoid.

    Used by Split_Cont (89-... channels) and by the Split_Last variants (91-... channels).
    """

    def __init__(self, sf_in: int, dp_in: int, channels: Sequence[int]) -> None:
        super().__init__()
        self.convs_sf = nn.Sequential(
            *conv_stack(sf_in, channels, CONTEXT_DILATIONS), conv(channels[-1], 3, relu=False)
        )
        self.convs_dp = nn.Sequential(
            *conv_stack(dp_in, channels, CONTEXT_DILATIONS), conv(channels[-1], 1, relu=False), nn.Sigmoid()
        )

    def forward(self, x_sf: torch.Tensor, x_dp: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(scene-flow residual, disparity in (0, 1))."""
        return self.convs_sf(x_sf), self.convs_dp(x_dp)


class MonoSceneFlowSplitContext(nn.Module):
    """The official decoder-split ablation with separate context networks (5,751,606 parameters)."""

    def __init__(self, mask_threshold: float = OFFICIAL_MASK_THRESHOLD) -> None:
        super().__init__()
        self.feature_pyramid_extractor = FeaturePyramid(PYRAMID_CHANNELS)
        self.warping_layer_sf = SceneFlowWarp(mask_threshold)
        self.flow_estimators = nn.ModuleList()
        self.upconv_layers = nn.ModuleList()
        for level, channels in enumerate(PYRAMID_CHANNELS[::-1][:NUM_LEVELS]):
            extra = 0 if level == 0 else DECODER_FEATURE + 3 + 1
            self.flow_estimators.append(SceneFlowDecoder(CORRELATION_CHANNELS + channels + extra))
            if level > 0:
                self.upconv_layers.append(UpConv(DECODER_FEATURE, DECODER_FEATURE))
        self.context_networks = SeparateContextNetworks(
            DECODER_FEATURE + 3, DECODER_FEATURE + 1, SPLIT_BASE_CONTEXT_CHANNELS
        )

    @property
    def mask_threshold(self) -> float:
        return self.warping_layer_sf.mask_threshold

    def run_pwc(self, image_t, image_t1, k_t, k_t1) -> dict[str, list[torch.Tensor]]:
        """One pass: ``flow_f``, ``flow_b``, ``disp_l1``, ``disp_l2``, five scales each, finest first."""
        input_size = (int(image_t.shape[2]), int(image_t.shape[3]))
        pyramid_t = self.feature_pyramid_extractor(image_t)
        pyramid_t1 = self.feature_pyramid_extractor(image_t1)
        estimates: dict[str, list[torch.Tensor]] = {name: [] for name in QUANTITIES}
        for level in range(NUM_LEVELS):
            x1, x2 = pyramid_t[level], pyramid_t1[level]
            h, w = int(x1.shape[2]), int(x1.shape[3])
            decoder = self.flow_estimators[level]
            if level == 0:
                x1_out, flow_f, disp_l1 = decoder(torch.cat([cost_volume(x1, x2), x1], dim=1))
                x2_out, flow_b, disp_l2 = decoder(torch.cat([cost_volume(x2, x1), x2], dim=1))
            else:
                flow_f, flow_b = resize_as(flow_f, h, w), resize_as(flow_b, h, w)
                disp_l1, disp_l2 = resize_as(disp_l1, h, w), resize_as(disp_l2, h, w)
                upconv = self.upconv_layers[level - 1]
                x1_out, x2_out = upconv(x1_out), upconv(x2_out)
                x2_warp = self.warping_layer_sf(x2, flow_f, disp_l1, k_t, input_size)
                x1_warp = self.warping_layer_sf(x1, flow_b, disp_l2, k_t1, input_size)
                x1_out, res_f, disp_l1 = decoder(
                    torch.cat([cost_volume(x1, x2_warp), x1, x1_out, flow_f, disp_l1], 1)
                )
                x2_out, res_b, disp_l2 = decoder(
                    torch.cat([cost_volume(x2, x1_warp), x2, x2_out, flow_b, disp_l2], 1)
                )
                flow_f, flow_b = flow_f + res_f, flow_b + res_b
            if level < NUM_LEVELS - 1:
                disp_l1 = torch.sigmoid(disp_l1) * DISP_SCALE
                disp_l2 = torch.sigmoid(disp_l2) * DISP_SCALE
            else:
                ctx_f, disp_l1 = self.context_networks(
                    torch.cat([x1_out, flow_f], 1), torch.cat([x1_out, disp_l1], 1)
                )
                ctx_b, disp_l2 = self.context_networks(
                    torch.cat([x2_out, flow_b], 1), torch.cat([x2_out, disp_l2], 1)
                )
                flow_f, flow_b = flow_f + ctx_f, flow_b + ctx_b
            for name, value in zip(QUANTITIES, (flow_f, flow_b, disp_l1, disp_l2), strict=True):
                estimates[name].append(value)
        return finest_first(estimates, pyramid_t, input_size)

    def forward(self, image_t, image_t1, k_t, k_t1, k_t_flip, k_t1_flip) -> dict[str, list[torch.Tensor]]:
        """Normal pass, mirrored pass and border blend (the official test-time forward)."""
        return two_pass_forward(self.run_pwc, image_t, image_t1, k_t, k_t1, k_t_flip, k_t1_flip)
