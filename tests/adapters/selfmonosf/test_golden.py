"""Self-Mono-SF port vs the official code's outputs on KITTI frame 000139 (random seed-0 checkpoint).

Tolerance: every array is compared relative to its own maximum magnitude, |ours - golden| <= 2e-5 * max|golden|.
Float32 has a unit roundoff of 6e-8; the ~30 convolutions along any path sum up to 3,000 products each, and
a different (but equally valid) summation order moves results by a few 1e-7 relative to the values they are
built from. The official code itself differs by up to 1.4e-5 of the maximum between 1 and 2 threads
(reference/selfmonosf/variants/README.md), so no port can be held tighter than that; 2e-5 sits just above it.
The inputs after resizing and the K matrices involve a handful of float32 operations in the same order as
the official code and must match exactly. Measured here: <= 2.3e-6 of the maximum for every array.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from monosf.adapters.io.kitti_frames import load_pair
from monosf.adapters.selfmonosf.adapter import SelfMonoSFAdapter, prediction_from_outputs
from monosf.adapters.selfmonosf.network import NUM_LEVELS, QUANTITIES

from tests.conftest import shared_path

REL_TOL = 2e-5
EXACT_KEYS = (
    "input_k_l1",
    "input_k_l2",
    "input_size",
    "input_l1_aug",
    "input_l2_aug",
    "input_k_l1_aug",
    "input_k_l2_aug",
    "input_k_l1_flip_aug",
    "input_k_l2_flip_aug",
    "aug_size",
)
NETWORK_KEYS = tuple(f"{n}{pp}_{i}" for pp in ("", "_pp") for n in QUANTITIES for i in range(NUM_LEVELS))
EVAL_KEYS = ("out_disp_l_pp", "out_flow_pp", "out_disp_l_pp_next")
COARSEST_KEYS = tuple(f"{n}{pp}_{NUM_LEVELS - 1}" for pp in ("", "_pp") for n in QUANTITIES)


def relative_to_max(ours: np.ndarray, golden: np.ndarray) -> float:
    """max |ours - golden| / max |golden| (shapes must agree)."""
    assert ours.shape == golden.shape
    return float(np.abs(ours.astype(np.float64) - golden).max() / np.abs(golden).max())


@pytest.fixture(scope="module")
def demo_pair():
    return load_pair(shared_path("kitti", "selfmonosf_demo_000139"), "000139")


@pytest.fixture(scope="module")
def random_checkpoint():
    return shared_path("reference", "selfmonosf", "selfmonosf_random_seed0.ckpt")


@pytest.fixture(scope="module")
def robust_run(demo_pair, random_checkpoint):
    """One full test-time run with threshold 0.999 (the golden's), 2 threads; all arrays as numpy."""
    torch.set_num_threads(2)
    adapter = SelfMonoSFAdapter(random_checkpoint, warp_mask_threshold=0.999, threads=2)
    arrays = {k: v.numpy() for k, v in adapter.outputs(demo_pair).items()}
    with torch.inference_mode():
        pyramid = adapter.network.feature_pyramid_extractor(torch.from_numpy(arrays["input_l1_aug"]))
    arrays.update({f"dbg_pyramid_l1_{i}": p.numpy() for i, p in enumerate(pyramid)})
    return adapter, arrays


@pytest.fixture(scope="module")
def robust_golden():
    return np.load(shared_path("reference", "selfmonosf", "golden_000139_robustmask.npz"))


def test_width_lookup_chose_the_golden_intrinsics(robust_run, demo_pair):
    adapter, arrays = robust_run
    assert demo_pair.intrinsics is None  # the demo folder has no calib file: width 1242 -> 2011_09_26
    assert adapter.describe()["intrinsics_sources"] == {"width-lookup:2011_09_26": 1}
    np.testing.assert_allclose(
        arrays["input_k_l1"][0], [[721.5377, 0, 609.5593], [0, 721.5377, 172.8540], [0, 0, 1]]
    )


@pytest.mark.parametrize("key", EXACT_KEYS)
def test_inputs_and_intrinsics_match_exactly(robust_run, robust_golden, key):
    np.testing.assert_array_equal(robust_run[1][key], robust_golden[key])


@pytest.mark.parametrize("key", NETWORK_KEYS + tuple(f"dbg_pyramid_l1_{i}" for i in range(6)))
def test_network_outputs_match_robust_golden(robust_run, robust_golden, key):
    assert relative_to_max(robust_run[1][key], robust_golden[key]) <= REL_TOL


@pytest.mark.parametrize("key", EVAL_KEYS)
def test_original_resolution_outputs_match_robust_golden(robust_run, robust_golden, key):
    assert relative_to_max(robust_run[1][key], robust_golden[key]) <= REL_TOL


def test_every_golden_array_is_checked(robust_golden):
    checked = set(EXACT_KEYS + NETWORK_KEYS + EVAL_KEYS) | {f"dbg_pyramid_l1_{i}" for i in range(6)}
    assert set(robust_golden.files) == checked


def test_prediction_arrays_are_the_evaluation_outputs(robust_run, demo_pair):
    arrays = robust_run[1]
    prediction = prediction_from_outputs({k: torch.from_numpy(v) for k, v in arrays.items()})
    h, w = demo_pair.size
    assert prediction.disp_0.shape == (h, w) and prediction.flow.shape == (h, w, 2)
    np.testing.assert_array_equal(prediction.disp_0, arrays["out_disp_l_pp"][0, 0])
    np.testing.assert_array_equal(prediction.disp_1, arrays["out_disp_l_pp_next"][0, 0])
    np.testing.assert_array_equal(prediction.flow[..., 0], arrays["out_flow_pp"][0, 0])
    np.testing.assert_array_equal(prediction.flow[..., 1], arrays["out_flow_pp"][0, 1])
    # depth = clamp(fx * 0.54 / d, 1e-3, 80) with the original fx (d > 0 everywhere here)
    np.testing.assert_allclose(prediction.depth, 721.5377 * 0.54 / prediction.disp_0, rtol=1e-6)


@pytest.fixture(scope="module")
def official_run(demo_pair, random_checkpoint):
    torch.set_num_threads(2)
    adapter = SelfMonoSFAdapter(random_checkpoint, warp_mask_threshold=1.0, threads=2)
    arrays = {k: v.numpy() for k, v in adapter.outputs(demo_pair).items()}
    with torch.inference_mode():
        pyramid = adapter.network.feature_pyramid_extractor(torch.from_numpy(arrays["input_l1_aug"]))
    arrays["dbg_pyramid_l1_4"] = pyramid[4].numpy()
    assert adapter.describe()["options"]["warp_mask_rule"] == "official"
    return arrays


@pytest.mark.parametrize("key", EXACT_KEYS + COARSEST_KEYS + ("dbg_pyramid_l1_4",))
def test_official_threshold_matches_official_golden_at_the_coarsest_level(official_run, key):
    """Threshold 1.0: only level-0 outputs (index 4, no warping involved) are reproducible (pitfall 2)."""
    golden = np.load(shared_path("reference", "selfmonosf", "golden_000139_official.npz"))
    if key in EXACT_KEYS:
        np.testing.assert_array_equal(official_run[key], golden[key])
    else:
        assert relative_to_max(official_run[key], golden[key]) <= REL_TOL
