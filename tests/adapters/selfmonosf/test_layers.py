"""Blocks of the Self-Mono-SF port: state-dict layout, correlation, warping, flip post-processing."""

from __future__ import annotations

import pytest
import torch
from monosf.adapters.selfmonosf import postprocess
from monosf.adapters.selfmonosf.correlation import correlation
from monosf.adapters.selfmonosf.network import MonoSceneFlow
from monosf.adapters.selfmonosf.warping import warp_by_scene_flow

from tests.conftest import shared_path


def test_state_dict_keys_and_shapes_equal_the_official_list():
    listing = shared_path("reference", "selfmonosf", "state_dict_keys.txt").read_text().splitlines()
    official = {}
    for line in listing:
        if line.startswith("#") or not line.strip():
            continue
        key, shape, _ = line.split("\t")
        official[key.removeprefix("_model.")] = tuple(int(n) for n in shape.split("x"))
    ours = {key: tuple(value.shape) for key, value in MonoSceneFlow().state_dict().items()}
    assert list(ours) == list(official)  # same keys in the same order
    assert ours == official
    assert sum(value.numel() for value in MonoSceneFlow().state_dict().values()) == 5_755_000


def test_decoder_input_widths():
    widths = [decoder.convs[0][0].in_channels for decoder in MonoSceneFlow().flow_estimators]
    assert widths == [337, 309, 245, 213, 181]  # 81 + C_l (+ 32 + 3 + 1 for l > 0)


def test_correlation_by_hand():
    # f1 = 1 everywhere (2 channels); f2 channel 0 = 10 * y + x, channel 1 = 0: corr = mean over c = (10 y + x) / 2
    f1 = torch.ones(1, 2, 3, 3)
    f2 = torch.zeros(1, 2, 3, 3)
    f2[0, 0] = torch.tensor([[0.0, 1, 2], [10, 11, 12], [20, 21, 22]])
    corr = correlation(f1, f2)
    assert corr.shape == (1, 81, 3, 3)

    def channel(dy: int, dx: int) -> int:
        return (dy + 4) * 9 + (dx + 4)

    assert corr[0, channel(0, 0), 1, 1].item() == 5.5  # f2 at (1, 1) = 11
    assert corr[0, channel(-1, 1), 1, 1].item() == 1.0  # f2 at (0, 2) = 2
    assert corr[0, channel(1, -1), 1, 1].item() == 10.0  # f2 at (2, 0) = 20
    assert corr[0, channel(0, 2), 1, 1].item() == 0.0  # (1, 3) is outside: zero padding
    assert corr[0, channel(2, 2), 0, 0].item() == 11.0  # f2 at (2, 2) = 22


def test_correlation_equals_the_definition_on_random_maps():
    torch.manual_seed(0)
    f1, f2 = torch.randn(2, 5, 6, 7), torch.randn(2, 5, 6, 7)
    corr = correlation(f1, f2)
    expected = torch.zeros_like(corr)
    for dy in range(-4, 5):
        for dx in range(-4, 5):
            for y in range(6):
                for x in range(7):
                    if 0 <= y + dy < 6 and 0 <= x + dx < 7:
                        expected[:, (dy + 4) * 9 + dx + 4, y, x] = (
                            f1[:, :, y, x] * f2[:, :, y + dy, x + dx]
                        ).mean(1)
    torch.testing.assert_close(corr, expected, rtol=1e-5, atol=1e-6)


def warp_inputs(sf_x: float):
    """4 x 8 features; disparity 0.54 px everywhere (normalised: 0.54 / 8) with fx = 8 -> depth 8 m."""
    x = torch.arange(32.0).view(1, 1, 4, 8).repeat(1, 2, 1, 1)
    x[:, 1] *= -1
    sf = torch.zeros(1, 3, 4, 8)
    sf[:, 0] = sf_x
    disp = torch.full((1, 1, 4, 8), 0.54 / 8)
    k = torch.tensor([[[8.0, 0.0, 3.5], [0.0, 8.0, 1.5], [0.0, 0.0, 1.0]]])
    return x, sf, disp, k


def test_zero_scene_flow_warps_to_the_same_features():
    x, sf, disp, k = warp_inputs(0.0)
    warped = warp_by_scene_flow(x, sf, disp, k, input_size=(4, 8), mask_threshold=0.999)
    torch.testing.assert_close(warped, x, atol=1e-4, rtol=0)


def test_one_pixel_shift_samples_the_right_neighbour_and_masks_the_border():
    # 1 m to the right at 8 m depth with fx = 8: u' = u + 8 * 1 / 8 = u + 1
    x, sf, disp, k = warp_inputs(1.0)
    warped = warp_by_scene_flow(x, sf, disp, k, input_size=(4, 8), mask_threshold=0.999)
    torch.testing.assert_close(warped[..., :7], x[..., 1:], atol=1e-4, rtol=0)
    assert warped[..., 7].abs().max().item() == 0.0  # sampled outside the image: masked


def test_half_pixel_shift_keeps_interior_pixels_and_drops_partly_outside_ones():
    x, sf, disp, k = warp_inputs(0.5)
    warped = warp_by_scene_flow(x, sf, disp, k, input_size=(4, 8), mask_threshold=0.999)
    torch.testing.assert_close(warped[..., :7], 0.5 * (x[..., :7] + x[..., 1:]), atol=1e-4, rtol=0)
    assert warped[..., 7].abs().max().item() == 0.0  # half of its bilinear weight lies outside


@pytest.mark.parametrize("sf_x", [0.5, 1.0, -2.25])
@pytest.mark.parametrize("threshold", [1.0, 0.999, 0.4])
def test_mask_in_the_grid_equals_masking_the_result(sf_x, threshold):
    x, sf, disp, k = warp_inputs(sf_x)
    multiplied = warp_by_scene_flow(x, sf, disp, k, input_size=(4, 8), mask_threshold=threshold)
    in_grid = warp_by_scene_flow(
        x, sf, disp, k, input_size=(4, 8), mask_threshold=threshold, mask_in_grid=True
    )
    assert torch.equal(in_grid, multiplied)
    if threshold > 0.5:  # every shift leaves a border column less than half covered
        assert (multiplied == 0).any()


def test_mask_in_the_grid_needs_two_pixels_per_side():
    x, sf, disp, k = warp_inputs(1.0)
    with pytest.raises(ValueError, match="2 x 2"):
        warp_by_scene_flow(x[:, :, :1], sf[:, :, :1], disp[:, :, :1], k, (4, 8), mask_in_grid=True)


def test_level_intrinsics_scale_with_the_feature_size():
    # The same scene at half the input size: K is halved inside the layer, the 1-pixel shift stays 1 pixel.
    x, sf, disp, k_level = warp_inputs(1.0)
    k_input = k_level.clone()
    k_input[:, :2] *= 2
    warped = warp_by_scene_flow(x, sf, disp, k_input, input_size=(8, 16), mask_threshold=0.999)
    torch.testing.assert_close(warped[..., :7], x[..., 1:], atol=1e-4, rtol=0)


def test_border_blend_weights_by_hand():
    # width 21: x = k / 20, left = 1 - clamp(k - 1, 0, 1) = [1, 1, 0, ...], right its mirror
    left, right = postprocess.border_blend_weights(21, torch.zeros(1))
    assert left.flatten().tolist() == [1.0, 1.0] + [0.0] * 19
    assert right.flatten().tolist() == [0.0] * 19 + [1.0, 1.0]
    blended = postprocess.border_blend(torch.zeros(1, 1, 1, 21), torch.ones(1, 1, 1, 21))
    # left border from the flipped pass (1), right border from the normal pass (0), the middle averaged
    assert blended.flatten().tolist() == [1.0, 1.0] + [0.5] * 17 + [0.0, 0.0]
    banded = postprocess.border_blend_banded(torch.zeros(1, 1, 1, 21), torch.ones(1, 1, 1, 21))
    assert banded.flatten().tolist() == blended.flatten().tolist()


@pytest.mark.parametrize("width", [3, 11, 20, 21, 104, 832, 1242])
def test_banded_border_blend_is_bit_identical_to_the_formula(width):
    generator = torch.Generator().manual_seed(width)
    normal = torch.randn(2, 4, 5, width, generator=generator) * 100
    unflipped = torch.randn(2, 4, 5, width, generator=generator) * 100
    normal[0, 0, 0], unflipped[0, 0, 0] = 0.0, -0.0  # a row of signed zeros: the sign must survive too
    expected = postprocess.border_blend(normal, unflipped)
    banded = postprocess.border_blend_banded(normal, unflipped)
    assert torch.equal(banded, expected)
    assert torch.equal(torch.signbit(banded), torch.signbit(expected))


def test_unflip_mirrors_and_negates_scene_flow_x():
    flow = torch.arange(12.0).view(1, 3, 1, 4)
    unflipped = postprocess.unflip_scene_flow(flow)
    assert unflipped[0, :, 0].tolist() == [
        [-3.0, -2.0, -1.0, -0.0],
        [7.0, 6.0, 5.0, 4.0],
        [11.0, 10.0, 9.0, 8.0],
    ]
    assert postprocess.unflip_disparity(flow[:, :1])[0, 0, 0].tolist() == [3.0, 2.0, 1.0, 0.0]


def test_unflip_estimates_is_the_two_unflips_in_one():
    estimates = torch.arange(16.0).view(1, 4, 1, 4)  # scene flow x, y, z; disparity
    unflipped = postprocess.unflip_estimates(estimates)
    assert unflipped[0, :, 0].tolist() == [
        [-3.0, -2.0, -1.0, -0.0],
        [7.0, 6.0, 5.0, 4.0],
        [11.0, 10.0, 9.0, 8.0],
        [15.0, 14.0, 13.0, 12.0],
    ]
    assert torch.equal(unflipped[:, :3], postprocess.unflip_scene_flow(estimates[:, :3]))
    assert torch.equal(unflipped[:, 3:], postprocess.unflip_disparity(estimates[:, 3:]))


@pytest.mark.parametrize("threshold", [0.999, 1.0])
def test_mask_threshold_reaches_the_warping_layer(threshold):
    assert MonoSceneFlow(mask_threshold=threshold).warping_layer_sf.mask_threshold == threshold
