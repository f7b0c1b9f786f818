"""The two resize rules: align-corners bilinear in numpy (hand-computed and against PyTorch) and cv2 linear."""

from __future__ import annotations

import numpy as np
import pytest
from monosf.metrics.depth.resize import resize_align_corners, resize_cv2_linear, sample_align_corners
from monosf.metrics.errors import InputError


def test_align_corners_2x2_to_3x3_by_hand():
    a = np.array([[0.0, 1.0], [2.0, 3.0]])
    expected = np.array([[0.0, 0.5, 1.0], [1.0, 1.5, 2.0], [2.0, 2.5, 3.0]])
    np.testing.assert_array_equal(resize_align_corners(a, 3, 3), expected)


def test_align_corners_1x3_to_1x5_and_down_to_1x2_by_hand():
    a = np.array([[0.0, 4.0, 8.0]])
    # x = j * (3 - 1) / (5 - 1) = 0, 0.5, 1, 1.5, 2
    np.testing.assert_array_equal(resize_align_corners(a, 1, 5), [[0.0, 2.0, 4.0, 6.0, 8.0]])
    # down to 2: x = 0, 2 -> the corners
    np.testing.assert_array_equal(resize_align_corners(a, 1, 2), [[0.0, 8.0]])
    # to height 3 from height 1: every row samples row 0
    np.testing.assert_array_equal(resize_align_corners(a, 3, 3), np.repeat(a, 3, axis=0))


def test_align_corners_single_output_pixel_takes_the_top_left():
    a = np.arange(12.0).reshape(3, 4)
    assert resize_align_corners(a, 1, 1).tolist() == [[0.0]]


def test_same_size_is_identity():
    a = np.random.default_rng(0).random((5, 7))
    np.testing.assert_array_equal(resize_align_corners(a, 5, 7), a)


def test_pointwise_sampling_equals_the_full_resize():
    a = np.random.default_rng(1).random((8, 26))
    full = resize_align_corners(a, 37, 124)
    rows = np.array([0, 3, 36, 17])
    cols = np.array([0, 123, 5, 60])
    np.testing.assert_array_equal(sample_align_corners(a, (37, 124), rows, cols), full[rows, cols])


@pytest.mark.parametrize(
    ("size_in", "size_out"), [((8, 26), (375, 1242)), ((256, 832), (370, 1224)), ((7, 5), (3, 2))]
)
def test_align_corners_matches_torch(size_in, size_out):
    torch = pytest.importorskip("torch")  # reference only; metrics/ never imports torch
    a = np.random.default_rng(2).random(size_in).astype(np.float32)
    reference = torch.nn.functional.interpolate(
        torch.from_numpy(a)[None, None], size=size_out, mode="bilinear", align_corners=True
    )[0, 0].numpy()
    np.testing.assert_allclose(resize_align_corners(a, *size_out), reference, rtol=2e-6, atol=1e-7)


def test_cv2_linear_uses_half_pixel_centres():
    a = np.array([[0.0, 4.0]], dtype=np.float32)
    # x_src = (j + 0.5) * 2 / 4 - 0.5 = -0.25, 0.25, 0.75, 1.25 -> clamped at the borders
    np.testing.assert_allclose(resize_cv2_linear(a, 1, 4), [[0.0, 1.0, 3.0, 4.0]], atol=1e-6)


def test_bad_sizes_are_input_errors():
    with pytest.raises(InputError, match="output size"):
        resize_align_corners(np.ones((2, 2)), 0, 3)
    with pytest.raises(InputError, match="H x W"):
        resize_cv2_linear(np.ones(3), 2, 2)
