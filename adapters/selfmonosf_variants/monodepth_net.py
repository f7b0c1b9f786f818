"""ResNet-18 MonoDepth (Godard et al.) as in the official ``modules_monodepth`` (MonoDepth-PyTorch port).

Module and attribute names reproduce the official state-dict keys (``_mono_resnet18.conv1.conv_base.weight``
...). Building blocks:

* ``ConvBnElu``: k x k conv (bias) on a zero-padded input (padding floor((k-1)/2)), BatchNorm, ELU;
* ``ResidualBlock``: ELU(BN(conv2(conv1(x)) + conv3(x))), conv3 a 1 x 1 projection (always applied);
* ``UpConv``: x2 bilinear upsampling (align_corners=True), then a 3 x 3 ConvBnElu;
* ``DisparityHead``: 3 x 3 conv, BatchNorm(1), then 0.3 * sigmoid.

Encoder at 256 x 512: conv1 (7 x 7, stride 2) 64 @ 128 x 256, zero-padded 3 x 3 max pool 64 @ 64 x 128, then
four two-block stages (stride 2) of 64, 128, 256, 512 channels down to 4 x 8. The decoder upsamples back
with skips and predicts four disparities (fractions of the width) at 1/8, 1/4, 1/2 and full resolution.
The CamConv version puts the six CAM-Conv maps in front of every skip and of the deepest feature.
"""

from __future__ import annotations

import torch
import torch.nn as nn
import torch.nn.functional as F
from monosf.adapters.selfmonosf_variants.camconv import NUM_MAPS, camconv_maps, prepend_maps


class ConvBnElu(nn.Module):
    """conv (k x k, stride s, zero padding floor((k-1)/2)) -> BatchNorm -> ELU."""

    def __init__(self, ch_in: int, ch_out: int, kernel_size: int, stride: int) -> None:
        super().__init__()
        self.conv_base = nn.Conv2d(ch_in, ch_out, kernel_size, stride=stride, padding=(kernel_size - 1) // 2)
        self.normalize = nn.BatchNorm2d(ch_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.elu(self.normalize(self.conv_base(x)))


class ResidualBlock(nn.Module):
    """ELU(BN(conv2(conv1(x)) + conv3(x))) with conv3 a strided 1 x 1 projection."""

    def __init__(self, ch_in: int, ch_out: int, stride: int) -> None:
        super().__init__()
        self.conv1 = ConvBnElu(ch_in, ch_out, 3, stride)
        self.conv2 = ConvBnElu(ch_out, ch_out, 3, 1)
        self.conv3 = nn.Conv2d(ch_in, ch_out, kernel_size=1, stride=stride)
        self.normalize = nn.BatchNorm2d(ch_out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.elu(self.normalize(self.conv2(self.conv1(x)) + self.conv3(x)))


def residual_stage(ch_in: int, ch_out: int, blocks: int, stride: int) -> nn.Sequential:
    """``blocks`` residual blocks; only the first changes channels and stride."""
    layers = [ResidualBlock(ch_in, ch_out, stride)]
    layers += [ResidualBlock(ch_out, ch_out, 1) for _ in range(1, blocks)]
    return nn.Sequential(*layers)


class UpConv(nn.Module):
    """x2 bilinear upsampling (align_corners=True) followed by a 3 x 3 ConvBnElu."""

    def __init__(self, ch_in: int, ch_out: int) -> None:
        super().__init__()
        self.conv1 = ConvBnElu(ch_in, ch_out, 3, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv1(F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=True))


class DisparityHead(nn.Module):
    """0.3 * sigmoid(BN(conv3x3(x))): a disparity in (0, 0.3) of the image width."""

    def __init__(self, ch_in: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(ch_in, 1, kernel_size=3, stride=1, padding=1)
        self.normalize = nn.BatchNorm2d(1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return 0.3 * torch.sigmoid(self.normalize(self.conv1(x)))


def _max_pool_zero_padded(x: torch.Tensor) -> torch.Tensor:
    """3 x 3 max pool, stride 2, on an input padded with zeros (not -inf: ELU outputs can be negative)."""
    return F.max_pool2d(F.pad(x, (1, 1, 1, 1)), kernel_size=3, stride=2)


def _upsample2(x: torch.Tensor) -> torch.Tensor:
    return F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=True)


class ResNet18MonoDepth(nn.Module):
    """``Resnet18_MonoDepth_Single`` (``camconv=False``) or ``..._CamConv`` (``camconv=True``)."""

    def __init__(self, camconv: bool = False) -> None:
        super().__init__()
        self.camconv = camconv
        extra = NUM_MAPS if camconv else 0
        self.conv1 = ConvBnElu(3, 64, 7, 2)
        self.conv2 = residual_stage(64, 64, 2, 2)
        self.conv3 = residual_stage(64, 128, 2, 2)
        self.conv4 = residual_stage(128, 256, 2, 2)
        self.conv5 = residual_stage(256, 512, 2, 2)
        self.upconv6 = UpConv(512 + extra, 512)
        self.iconv6 = ConvBnElu(256 + 512 + extra, 512, 3, 1)
        self.upconv5 = UpConv(512, 256)
        self.iconv5 = ConvBnElu(128 + 256 + extra, 256, 3, 1)
        self.upconv4 = UpConv(256, 128)
        self.iconv4 = ConvBnElu(64 + 128 + extra, 128, 3, 1)
        self.disp4_layer = DisparityHead(128)
        self.upconv3 = UpConv(128, 64)
        self.iconv3 = ConvBnElu(64 + 64 + 1 + extra, 64, 3, 1)
        self.disp3_layer = DisparityHead(64)
        self.upconv2 = UpConv(64, 32)
        self.iconv2 = ConvBnElu(64 + 32 + 1 + extra, 32, 3, 1)
        self.disp2_layer = DisparityHead(32)
        self.upconv1 = UpConv(32, 16)
        self.iconv1 = ConvBnElu(16 + 1, 16, 3, 1)
        self.disp1_layer = DisparityHead(16)

    def forward(self, image: torch.Tensor, k: torch.Tensor | None = None) -> list[torch.Tensor]:
        """Disparities [full, 1/2, 1/4, 1/8 resolution] for B x 3 x H x W images in [0, 1].

        ``k`` (B x 3 x 3, at the image resolution) is required by the CamConv version only.
        """
        x1 = self.conv1(image)
        x_pool1 = _max_pool_zero_padded(x1)
        x2 = self.conv2(x_pool1)
        x3 = self.conv3(x2)
        x4 = self.conv4(x3)
        x5 = self.conv5(x4)
        skips = [x1, x_pool1, x2, x3, x4]
        if self.camconv:
            if k is None:
                raise ValueError("the CamConv MonoDepth needs the intrinsics k")
            maps = camconv_maps(k, image.shape[2], image.shape[3])
            skips = [prepend_maps(maps, s) for s in skips]
            x5 = prepend_maps(maps, x5)
        skip1, skip2, skip3, skip4, skip5 = skips

        iconv6 = self.iconv6(torch.cat([self.upconv6(x5), skip5], dim=1))
        iconv5 = self.iconv5(torch.cat([self.upconv5(iconv6), skip4], dim=1))
        iconv4 = self.iconv4(torch.cat([self.upconv4(iconv5), skip3], dim=1))
        disp4 = self.disp4_layer(iconv4)
        iconv3 = self.iconv3(torch.cat([self.upconv3(iconv4), skip2, _upsample2(disp4)], dim=1))
        disp3 = self.disp3_layer(iconv3)
        iconv2 = self.iconv2(torch.cat([self.upconv2(iconv3), skip1, _upsample2(disp3)], dim=1))
        disp2 = self.disp2_layer(iconv2)
        iconv1 = self.iconv1(torch.cat([self.upconv1(iconv2), _upsample2(disp2)], dim=1))
        disp1 = self.disp1_layer(iconv1)
        return [disp1, disp2, disp3, disp4]


class MonoDepthModel(nn.Module):
    """The official ``MonoDepth_Baseline`` / ``MonoDepth_CamConv`` wrapper (state-dict keys ``_mono_resnet18.*``)."""

    def __init__(self, camconv: bool = False) -> None:
        super().__init__()
        self._mono_resnet18 = ResNet18MonoDepth(camconv=camconv)

    @property
    def camconv(self) -> bool:
        return self._mono_resnet18.camconv

    def forward(self, image: torch.Tensor, k: torch.Tensor | None = None) -> list[torch.Tensor]:
        return self._mono_resnet18(image, k)
