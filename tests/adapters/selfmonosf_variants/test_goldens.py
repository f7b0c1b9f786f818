"""Every saved array of each variant's golden.npz, reproduced by its adapter with hash weights.

The adapters (and the main model's, for ``MonoSceneFlow_fullmodel``) load an official-layout checkpoint
of hash weights (variants/README.md) through the checkpoint loader and run frame 000139 of the official
demo (no calibration file: K from the width lookup, 2011_09_26) with the warp-mask threshold 0.999 the
fixtures were made with. Each variant runs once, at full size (module-scoped); tolerances in
``variants_support``. The eight two-pass scene-flow networks dominate the run time (~10 CPU-seconds each,
about 100 CPU-seconds for the file).
"""

from __future__ import annotations

import numpy as np
import pytest
from monosf.adapters import registry
from monosf.adapters.base import Adapter
from monosf.adapters.io.kitti_frames import load_pair

from tests.variants_support import compare_to_golden, demo_image_path, hash_checkpoint, variant_dir

# golden folder -> (adapter, options)
VARIANTS = {
    "MonoSceneFlow_fullmodel": ("selfmonosf", {"warp_mask_threshold": 0.999}),  # the main model's adapter
    "MonoDepth_Baseline": ("monodepth-resnet18", {}),
    "MonoDepth_CamConv": ("monodepth-resnet18-camconv", {}),
    "MonoSceneFlow_DispOnly": ("selfmonosf-disp-only", {}),
    "MonoSceneFlow_FlowOnly": ("selfmonosf-flow-only", {"warp_mask_threshold": 0.999}),
    "MonoSceneFlow_CamConv": ("selfmonosf-camconv", {"warp_mask_threshold": 0.999}),
    "MonoSceneFlow_Split_Cont": ("selfmonosf-split-context", {"warp_mask_threshold": 0.999}),
    **{
        f"MonoSceneFlow_Split_Last{k}": (f"selfmonosf-split-last{k}", {"warp_mask_threshold": 0.999})
        for k in range(1, 6)
    },
}


@pytest.fixture(scope="module")
def demo_pair():
    return load_pair(demo_image_path("10").parent.parent, "000139")


@pytest.fixture(scope="module")
def run_variant(tmp_path_factory, demo_pair):
    """folder -> (adapter outputs by official name as arrays, golden arrays, adapter, outputs as tensors);
    each variant computed once."""
    cache: dict[str, tuple[dict, dict, Adapter, dict]] = {}

    def run(folder: str):
        if folder not in cache:
            golden = dict(np.load(variant_dir(folder) / "golden.npz"))
            name, options = VARIANTS[folder]
            checkpoint = hash_checkpoint(folder, tmp_path_factory.mktemp(folder))
            adapter = registry.create(name, checkpoint=checkpoint, **options)
            tensors = adapter.outputs(demo_pair)
            outputs = {key: value.numpy() for key, value in tensors.items()}
            cache[folder] = outputs, golden, adapter, tensors
        return cache[folder]

    return run


@pytest.mark.slow
@pytest.mark.parametrize("folder", list(VARIANTS))
def test_every_golden_array_is_reproduced(run_variant, folder):
    outputs, golden, _, _ = run_variant(folder)
    missing = sorted(set(golden) - set(outputs))
    assert not missing, f"{folder}: arrays not produced: {missing}"
    problems = [p for key in golden for p in compare_to_golden(f"{folder}/{key}", outputs[key], golden[key])]
    assert not problems, "\n".join(problems)


@pytest.mark.slow
def test_monodepth_outputs_are_exact_and_consistent(run_variant):
    # No warping is involved, so the port reproduces MonoDepth bit for bit; and the D1 disparity is the
    # post-processed disparity resized to 375 x 1242 times the width (spot check of one pixel's formula
    # would need the resize; instead the depth, which is elementwise, is checked against it).
    outputs, golden, _, _ = run_variant("MonoDepth_Baseline")
    for key in golden:
        np.testing.assert_array_equal(outputs[key], golden[key], err_msg=key)
    disp, depth = outputs["out_disp_l_pp"], outputs["out_depth_l_pp"]
    fx = outputs["input_k_l1_orig"][0, 0, 0]
    np.testing.assert_allclose(depth, np.clip(fx * 0.54 / disp, 1e-3, 80), rtol=1e-6)


@pytest.mark.slow
def test_flow_only_level0_flow_is_the_main_models_first_two_channels(run_variant):
    # With hash weights, level 0 of the flow-only network computes the first two of the main model's three
    # scene-flow channels (same keys, same leading hash values, same decoder input): a cross-check of two
    # independently made fixtures.
    outputs, _, _, _ = run_variant("MonoSceneFlow_FlowOnly")
    full = np.load(variant_dir("MonoSceneFlow_fullmodel") / "golden.npz")
    np.testing.assert_allclose(outputs["flow_f_4"], full["flow_f_4"][:, :2], rtol=0, atol=1e-6)


# What each paper row is scored on: disparity (D1) and depth, optical flow (Fl) only, or all of scene flow.
SCORED = {
    "MonoDepth_CamConv": {"disp_0": "out_disp_l_pp", "depth": "out_depth_l_pp"},
    "MonoSceneFlow_DispOnly": {"disp_0": "out_disp_l_pp", "depth": "out_depth_l_pp"},
    "MonoSceneFlow_FlowOnly": {"flow": "out_flow_pp"},
    "MonoSceneFlow_Split_Cont": {
        "disp_0": "out_disp_l_pp",
        "disp_1": "out_disp_l_pp_next",
        "flow": "out_flow_pp",
        "depth": "out_depth_l_pp",
    },
}


@pytest.mark.slow
@pytest.mark.parametrize("folder", list(SCORED))
def test_prediction_holds_the_official_evaluation_outputs(run_variant, folder):
    outputs, _, adapter, tensors = run_variant(folder)
    arrays = adapter.to_prediction(tensors).arrays()
    assert set(arrays) == set(SCORED[folder])  # what the variant cannot produce stays None
    for field, official in SCORED[folder].items():
        expected = outputs[official][0]
        expected = expected.transpose(1, 2, 0) if field == "flow" else expected[0]
        assert arrays[field].shape[:2] == (375, 1242) and arrays[field].dtype == np.float32
        np.testing.assert_array_equal(arrays[field], expected, err_msg=field)
