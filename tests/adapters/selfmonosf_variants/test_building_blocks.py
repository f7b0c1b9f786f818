"""Small hand-computed checks of the parts the ablation variants add to the main model."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from monosf.adapters.selfmonosf.network import two_pass_forward
from monosf.adapters.selfmonosf_variants.camconv import camconv_maps, prepend_maps
from monosf.adapters.selfmonosf_variants.flow_only import evaluation_flow
from monosf.adapters.selfmonosf_variants.flow_warping import warp_by_flow
from monosf.adapters.selfmonosf_variants.monodepth_pipeline import pil_bilinear_resize

K_SMALL = torch.tensor([[[2.0, 0.0, 1.0], [0.0, 4.0, 0.5], [0.0, 0.0, 1.0]]])


def test_camconv_maps_on_a_2x3_image():
    maps = camconv_maps(K_SMALL, 2, 3)[0].numpy()
    assert maps.shape == (6, 2, 3)
    np.testing.assert_allclose(maps[0], [[-1, 0, 1], [-1, 0, 1]])  # u / (W-1) * 2 - 1
    np.testing.assert_allclose(maps[1], [[-1, -1, -1], [1, 1, 1]])  # v / (H-1) * 2 - 1
    np.testing.assert_allclose(maps[2] * 256, [[-0.5, 0.5, 1.5]] * 2)  # u - cx + 0.5
    np.testing.assert_allclose(maps[3] * 256, [[0, 0, 0], [1, 1, 1]])  # v - cy + 0.5
    np.testing.assert_allclose(maps[4], [[math.atan(-0.25), math.atan(0.25), math.atan(0.75)]] * 2, rtol=1e-6)
    np.testing.assert_allclose(maps[5], [[0, 0, 0], [math.atan(0.25)] * 3], rtol=1e-6)


def test_prepend_maps_resizes_with_align_corners_and_puts_maps_first():
    maps = camconv_maps(K_SMALL, 2, 3)
    features = torch.full((1, 4, 2, 5), 7.0)
    out = prepend_maps(maps, features)
    assert out.shape == (1, 10, 2, 5)
    np.testing.assert_allclose(out[0, 0, 0].numpy(), [-1, -0.5, 0, 0.5, 1])  # corners kept, linear between
    assert torch.equal(out[:, 6:], features)


def test_camconv_maps_reject_bad_intrinsics():
    with pytest.raises(ValueError, match="B x 3 x 3"):
        camconv_maps(torch.eye(3), 4, 4)


X = torch.arange(12, dtype=torch.float32).view(1, 1, 3, 4)


def _uniform_flow(u: float, v: float) -> torch.Tensor:
    return torch.tensor([u, v]).view(1, 2, 1, 1).expand(1, 2, 3, 4).clone()


def test_flow_warp_by_zero_flow_is_the_identity():
    np.testing.assert_allclose(warp_by_flow(X, _uniform_flow(0, 0), 0.999).numpy(), X.numpy(), atol=1e-5)


def test_flow_warp_shifts_and_masks_pixels_sampled_outside():
    # u = +1: pixel j reads j + 1; the last column reads outside the image and is masked to 0.
    expected = [[1, 2, 3, 0], [5, 6, 7, 0], [9, 10, 11, 0]]
    np.testing.assert_allclose(warp_by_flow(X, _uniform_flow(1, 0), 0.999)[0, 0].numpy(), expected, atol=1e-5)
    # u = 0.5: the mean of neighbours; the last column has only half its taps inside: masked.
    expected = [[0.5, 1.5, 2.5, 0], [4.5, 5.5, 6.5, 0], [8.5, 9.5, 10.5, 0]]
    np.testing.assert_allclose(
        warp_by_flow(X, _uniform_flow(0.5, 0), 0.999)[0, 0].numpy(), expected, atol=1e-5
    )
    # v = -1: row i reads row i - 1; the first row is masked.
    expected = [[0, 0, 0, 0], [0, 1, 2, 3], [4, 5, 6, 7]]
    np.testing.assert_allclose(
        warp_by_flow(X, _uniform_flow(0, -1), 0.999)[0, 0].numpy(), expected, atol=1e-5
    )


def test_flow_only_evaluation_rescales_flow_by_the_size_ratio():
    flow = torch.stack([torch.full((2, 4), 1.0), torch.full((2, 4), -2.0)]).unsqueeze(0)
    out = evaluation_flow(flow, 6, 10)
    assert out.shape == (1, 2, 6, 10)
    np.testing.assert_allclose(out[0, 0].numpy(), 2.5, rtol=1e-6)  # u * 10 / 4
    np.testing.assert_allclose(out[0, 1].numpy(), -6.0, rtol=1e-6)  # v * 6 / 2


def test_two_pass_blends_whatever_quantities_a_pass_estimates():
    ramp = torch.linspace(0.0, 1.0, 40).view(1, 1, 1, 40).expand(1, 3, 2, 40)

    def run_pwc(image_t, image_t1, k_t, k_t1):
        return {"disp_l1": [image_t[:, :1]], "flow_f": [image_t]}

    k = torch.eye(3).unsqueeze(0)
    out = two_pass_forward(run_pwc, ramp, ramp, k, k, k, k)
    # The mirrored pass sees the mirrored ramp, so un-flipping restores the ramp: the blend changes nothing...
    torch.testing.assert_close(out["disp_l1_pp"][0], ramp[:, :1])
    torch.testing.assert_close(out["flow_f_pp"][0][:, 1:], ramp[:, 1:])
    # ...except for the X of scene flow, negated by un-flipping: -x on the left 5 %, +x on the right 5 %
    # (x = column / 39), and the mean 0 in the middle.
    x_flow = out["flow_f_pp"][0][0, 0, 0].numpy()
    np.testing.assert_allclose(x_flow[:2], [-0.0, -1 / 39], atol=1e-7)
    np.testing.assert_allclose(x_flow[-2:], [38 / 39, 1.0], atol=1e-7)
    np.testing.assert_allclose(x_flow[4:36], 0.0, atol=1e-7)
    assert set(out) == {"disp_l1", "flow_f", "disp_l1_pp", "flow_f_pp"}


def test_pil_bilinear_resize_is_antialiased():
    # 4 -> 2 pixels: PIL widens the triangle filter to 2 input pixels. Output pixel 0 (centre 1.0) weighs
    # inputs 0, 1, 2 by 0.75, 0.75, 0.25 (normalised by 1.75): 255 * 0.25 / 1.75 = 36.4 -> 36; output
    # pixel 1 weighs inputs 1, 2, 3 by 0.25, 0.75, 0.75: 255 * 1.5 / 1.75 = 218.6 -> 219. A plain
    # bilinear resize would give [0, 255].
    row = np.zeros((1, 4, 3), np.uint8)
    row[:, 2:] = 255
    assert pil_bilinear_resize(row, 1, 2)[..., 0].tolist() == [[36, 219]]
    assert pil_bilinear_resize(row.transpose(1, 0, 2), 2, 1)[..., 0].ravel().tolist() == [36, 219]
    with pytest.raises(ValueError, match="uint8 RGB"):
        pil_bilinear_resize(row.astype(np.float32), 1, 2)


def test_camconv_maps_follow_the_official_caching_order():
    # The official module caches the maps of its last initialisation: level 0 initialises with frame t's K,
    # then frame t+1's, so only the first decoder call of a pass sees frame t's maps.
    from monosf.adapters.selfmonosf_variants.sceneflow_camconv import CamConvMaps

    k_t1 = K_SMALL.clone()
    k_t1[0, 0, 2] = 2.0
    maps = CamConvMaps()
    with pytest.raises(RuntimeError, match="before begin"):
        maps.next_maps()
    maps.begin(K_SMALL, k_t1, 2, 3)
    seen = [maps.next_maps() for _ in range(3)]
    torch.testing.assert_close(seen[0], camconv_maps(K_SMALL, 2, 3))
    torch.testing.assert_close(seen[1], camconv_maps(k_t1, 2, 3))
    torch.testing.assert_close(seen[2], camconv_maps(k_t1, 2, 3))
    assert not torch.equal(seen[0], seen[1])
