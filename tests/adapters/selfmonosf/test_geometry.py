"""Camera geometry of the Self-Mono-SF port, on small hand-computed cases."""

from __future__ import annotations

import numpy as np
import torch
from monosf.adapters.selfmonosf import geometry


def k_batch(fx, fy, cx, cy) -> torch.Tensor:
    return torch.tensor([[[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]], dtype=torch.float32)


def test_inverse_of_a_pinhole_k_by_hand():
    # inv([[2, 0, 4], [0, 4, 8], [0, 0, 1]]) = [[1/2, 0, -2], [0, 1/4, -2], [0, 0, 1]]
    inverse = geometry.inverse_3x3(k_batch(2.0, 4.0, 4.0, 8.0))
    torch.testing.assert_close(
        inverse[0], torch.tensor([[0.5, 0.0, -2.0], [0.0, 0.25, -2.0], [0.0, 0.0, 1.0]])
    )


def test_inverse_of_general_matrices_matches_numpy():
    matrices = torch.tensor(
        [
            [[2.0, 1.0, 0.5], [-1.0, 3.0, 2.0], [0.25, 0.0, 1.0]],
            [[4.0, -2.0, 1.0], [3.0, 6.0, -4.0], [2.0, 1.0, 8.0]],
        ],
        dtype=torch.float64,
    )
    np.testing.assert_allclose(
        geometry.inverse_3x3(matrices).numpy(), np.linalg.inv(matrices.numpy()), rtol=1e-12
    )


def test_scale_and_flip_intrinsics():
    k = k_batch(721.5377, 721.5377, 609.5593, 172.8540)
    scaled = geometry.scale_intrinsics(k, 256 / 375, 832 / 1242)
    expected_fx = np.float32(721.5377) * np.float32(832 / 1242)
    assert scaled[0, 0, 0].item() == expected_fx and scaled[0, 1, 1].item() == np.float32(
        721.5377
    ) * np.float32(256 / 375)
    assert scaled[0, 2].tolist() == [0.0, 0.0, 1.0] and scaled[0, 0, 1].item() == 0.0
    flipped = geometry.flip_intrinsics(k_batch(500.0, 500.0, 300.0, 100.0), 832)
    assert flipped[0, 0, 2].item() == 532.0  # 832 - 300, not 831 - 300
    assert flipped[0, 1, 2].item() == 100.0


def test_disparity_to_depth_and_clamps():
    fx = torch.tensor([720.0])
    disp = torch.tensor([54.0, 0.0, 1e6, 4.86]).view(1, 1, 1, 4)
    depth = geometry.disparity_to_depth(disp, fx)
    # 720 * 0.54 / 54 = 7.2; zero disparity -> 80 (clamp); huge disparity -> 1e-3; 720 * 0.54 / 4.86 = 80
    torch.testing.assert_close(depth.flatten(), torch.tensor([7.2, 80.0, 1e-3, 80.0]))
    torch.testing.assert_close(
        geometry.depth_to_disparity(torch.tensor([7.2]).view(1, 1, 1, 1), fx).flatten(), torch.tensor([54.0])
    )


def test_pixel_grid_is_integer_indices():
    grid = geometry.pixel_grid(1, 2, 3, torch.zeros(1))
    assert grid[0, 0].tolist() == [[0, 1, 2], [0, 1, 2]]
    assert grid[0, 1].tolist() == [[0, 0, 0], [1, 1, 1]]
    assert grid[0, 2].tolist() == [[1, 1, 1], [1, 1, 1]]


def test_backproject_then_project_returns_the_grid():
    k = k_batch(100.0, 110.0, 3.5, 2.0)
    depth = torch.linspace(2.0, 40.0, 4 * 6).view(1, 1, 4, 6)
    points, grid = geometry.backproject(k, depth)
    # point (u=5, v=3): x = (5 - 3.5) / 100 * z, y = (3 - 2) / 110 * z
    z = depth[0, 0, 3, 5]
    torch.testing.assert_close(points[0, :, 3, 5], torch.stack([1.5 / 100 * z, 1.0 / 110 * z, z]))
    torch.testing.assert_close(geometry.project(k, points), grid[:, :2], atol=1e-4, rtol=0)


def test_sideways_scene_flow_gives_fx_times_shift_over_depth():
    # disparity 5.4 px with fx = 100 -> depth 100 * 0.54 / 5.4 = 10 m; 1 m to the right -> u += 100 * 1 / 10 = 10 px
    k = k_batch(100.0, 100.0, 4.0, 3.0)
    disp = torch.full((1, 1, 6, 8), 5.4)
    sf = torch.zeros(1, 3, 6, 8)
    sf[:, 0] = 1.0
    flow = geometry.scene_flow_to_optical_flow(k, sf, disp)
    torch.testing.assert_close(flow[:, 0], torch.full((1, 6, 8), 10.0), atol=1e-4, rtol=0)
    torch.testing.assert_close(flow[:, 1], torch.zeros(1, 6, 8), atol=1e-4, rtol=0)


def test_forward_motion_expands_around_the_principal_point():
    # 10 m deep, moving 5 m closer: pixel offsets from (cx, cy) double
    k = k_batch(100.0, 100.0, 4.0, 3.0)
    disp = torch.full((1, 1, 6, 8), 5.4)
    sf = torch.zeros(1, 3, 6, 8)
    sf[:, 2] = -5.0
    flow = geometry.scene_flow_to_optical_flow(k, sf, disp)
    u = torch.arange(8.0).view(1, 1, 8).expand(1, 6, 8)
    v = torch.arange(6.0).view(1, 6, 1).expand(1, 6, 8)
    torch.testing.assert_close(flow[:, 0], u - 4.0, atol=1e-4, rtol=0)
    torch.testing.assert_close(flow[:, 1], v - 3.0, atol=1e-4, rtol=0)
