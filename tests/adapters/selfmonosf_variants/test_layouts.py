"""Every variant's state dict equals its official checkpoint layout (manifest) key for key and shape, and its
parameter count is the one the reference README reports; a checkpoint of another variant is refused."""

from __future__ import annotations

import pytest
from monosf.adapters import registry
from monosf.adapters.hash_weights import read_manifest
from monosf.adapters.selfmonosf.network import MonoSceneFlow
from monosf.adapters.selfmonosf_variants.disp_only import MonoSceneFlowDispOnly
from monosf.adapters.selfmonosf_variants.flow_only import MonoSceneFlowFlowOnly
from monosf.adapters.selfmonosf_variants.monodepth_net import MonoDepthModel
from monosf.adapters.selfmonosf_variants.sceneflow_camconv import MonoSceneFlowCamConv
from monosf.adapters.selfmonosf_variants.split_context import MonoSceneFlowSplitContext
from monosf.adapters.selfmonosf_variants.split_decoder import MonoSceneFlowSplitLast
from monosf.metrics.errors import InputError

from tests.variants_support import hash_checkpoint, variant_dir

# folder -> (network factory, parameters per variants/README.md)
VARIANTS = {
    "MonoSceneFlow_fullmodel": (MonoSceneFlow, 5_755_000),
    "MonoSceneFlow_CamConv": (MonoSceneFlowCamConv, 5_789_560),
    "MonoSceneFlow_FlowOnly": (MonoSceneFlowFlowOnly, 5_740_012),
    "MonoSceneFlow_DispOnly": (MonoSceneFlowDispOnly, 5_265_958),
    "MonoSceneFlow_Split_Cont": (MonoSceneFlowSplitContext, 5_751_606),
    "MonoSceneFlow_Split_Last1": (lambda: MonoSceneFlowSplitLast(1), 5_752_764),
    "MonoSceneFlow_Split_Last2": (lambda: MonoSceneFlowSplitLast(2), 5_746_229),
    "MonoSceneFlow_Split_Last3": (lambda: MonoSceneFlowSplitLast(3), 5_752_349),
    "MonoSceneFlow_Split_Last4": (lambda: MonoSceneFlowSplitLast(4), 5_748_574),
    "MonoSceneFlow_Split_Last5": (lambda: MonoSceneFlowSplitLast(5), 5_751_674),
    "MonoDepth_Baseline": (lambda: MonoDepthModel(camconv=False), 20_225_036),
    "MonoDepth_CamConv": (lambda: MonoDepthModel(camconv=True), 20_306_252),
}


@pytest.mark.parametrize("folder", sorted(VARIANTS))
def test_state_dict_equals_the_official_layout(folder):
    factory, parameters = VARIANTS[folder]
    network = factory()
    manifest = read_manifest(variant_dir(folder) / "manifest.tsv")
    state = network.state_dict()
    assert list(state) == [key for key, _, _ in manifest]  # same keys, same order
    for key, shape, dtype in manifest:
        assert tuple(state[key].shape) == shape, key
        assert str(state[key].dtype) == f"torch.{dtype}", key
    assert sum(p.numel() for p in network.parameters()) == parameters


def test_a_checkpoint_of_another_variant_is_refused(tmp_path):
    # Split_Last2 weights into the Split_Last3 adapter: same key names, different shapes.
    checkpoint = hash_checkpoint("MonoSceneFlow_Split_Last2", tmp_path)
    with pytest.raises(InputError, match=r"does not fit MonoSceneFlowSplitLast.*has shape"):
        registry.create("selfmonosf-split-last3", checkpoint=checkpoint)
    # MonoDepth weights into the flow-only adapter: nothing in common.
    checkpoint = hash_checkpoint("MonoDepth_Baseline", tmp_path)
    with pytest.raises(InputError, match=r"missing key _model\.feature_pyramid_extractor"):
        registry.create("selfmonosf-flow-only", checkpoint=checkpoint)
