"""Hash weights of the variant fixtures (variants/README.md): generator, rules, manifest, official checkpoint."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
import torch
from monosf.adapters.hash_weights import (
    hash_state_dict,
    hash_tensor,
    read_manifest,
    splitmix64,
    uniform_stream,
    write_hash_checkpoint,
)
from monosf.metrics.errors import InputError

from tests.variants_support import variant_dir

MASK64 = (1 << 64) - 1
GAMMA = 0x9E3779B97F4A7C15


def splitmix64_reference(x: int) -> int:
    """The README's splitmix64 in Python integers (an independent implementation)."""
    z = (x + GAMMA) & MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return z ^ (z >> 31)


def test_splitmix64_matches_the_published_sequence_of_seed_zero():
    # SplitMix64 started at state 0 yields these three numbers (Vigna's reference splitmix64.c); the
    # README's function is one step of it applied to state k * gamma.
    states = np.array([0, GAMMA, (2 * GAMMA) & MASK64], dtype=np.uint64)
    assert [int(v) for v in splitmix64(states)] == [
        0xE220A8397B1DCDAF,
        0x6E789E6AA1B965F4,
        0x06C45D188009454F,
    ]


def test_uniform_stream_equals_the_integer_reference_for_a_key():
    key = "flow_estimators.0.conv_d1.0.bias"
    seed = zlib.crc32(key.encode("utf-8"))
    expected = [(splitmix64_reference((seed * GAMMA + i) & MASK64) >> 11) * 2.0**-53 for i in range(5)]
    assert uniform_stream(key, 5).tolist() == expected


def test_check_value_of_the_readme_first_pyramid_weight():
    key = "feature_pyramid_extractor.convs.0.0.0.weight"
    weight = hash_tensor(key, (32, 3, 3, 3))
    bound = math.sqrt(6 / 27)
    assert round(bound, 4) == 0.4714
    assert weight.dtype == np.float32 and weight.shape == (32, 3, 3, 3)
    # 864 values uniform in (-bound, bound): they fill the interval up to a few tenths of a percent.
    assert np.abs(weight).max() <= bound
    assert np.abs(weight).max() > 0.99 * bound
    first = (2 * uniform_stream(key, 1)[0] - 1) * bound
    assert weight.ravel()[0] == np.float32(first)


@pytest.mark.parametrize(
    ("key", "shape", "low", "high"),
    [
        ("bn.running_var", (64,), 0.5, 1.5),
        ("bn.running_mean", (64,), -0.1, 0.1),
        ("bn.weight", (64,), 0.9, 1.1),
        ("conv.bias", (64,), -0.1, 0.1),
        ("conv.weight", (4, 2, 3, 3), -math.sqrt(6 / 18), math.sqrt(6 / 18)),
    ],
)
def test_rules_by_key_suffix_and_rank(key, shape, low, high):
    values = hash_tensor(key, shape)
    assert values.dtype == np.float32 and values.shape == shape
    assert low <= values.min() and values.max() <= high
    assert len(np.unique(values)) == values.size  # a hash stream, not a constant


def test_batch_counter_is_an_int64_zero_scalar():
    value = hash_tensor("bn.num_batches_tracked", ())
    assert value.dtype == np.int64 and value.shape == () and value == 0


def test_same_key_and_prefix_give_the_same_leading_values():
    # The stream depends on the key only, so a 2-channel head starts like the 3-channel head of the
    # same key (why the flow-only variant's level-0 flow equals the main model's first two channels).
    three = hash_tensor("flow_estimators.0.conv_sf.0.weight", (3, 32, 3, 3))
    two = hash_tensor("flow_estimators.0.conv_sf.0.weight", (2, 32, 3, 3))
    np.testing.assert_array_equal(two, three[:2])
    assert not np.array_equal(hash_tensor("a.weight", (3, 3)), hash_tensor("b.weight", (3, 3)))


def test_read_manifest_parses_shapes_and_rejects_bad_lines(tmp_path):
    path = tmp_path / "manifest.tsv"
    path.write_text(
        "# key\tshape\tdtype\nconv.weight\t4x2x3x3\tfloat32\nbn.num_batches_tracked\tscalar\tint64\n"
    )
    assert read_manifest(path) == [
        ("conv.weight", (4, 2, 3, 3), "float32"),
        ("bn.num_batches_tracked", (), "int64"),
    ]
    path.write_text("conv.weight\t4x2x3x3\n")
    with pytest.raises(InputError, match="line 1 has 2 tab-separated fields"):
        read_manifest(path)
    path.write_text("conv.weight\t4xtwo\tfloat32\n")
    with pytest.raises(InputError, match="bad shape"):
        read_manifest(path)
    with pytest.raises(InputError, match="manifest not found"):
        read_manifest(tmp_path / "missing.tsv")


def test_manifest_dtype_must_match_the_rule():
    with pytest.raises(InputError, match="manifest dtype float32"):
        hash_state_dict([("bn.num_batches_tracked", (), "float32")])


def test_checkpoint_has_the_official_layout(tmp_path):
    rows = read_manifest(variant_dir("MonoSceneFlow_FlowOnly") / "manifest.tsv")
    path = write_hash_checkpoint(rows, tmp_path / "flow_only.ckpt")
    data = torch.load(path, weights_only=True)
    assert sorted(data) == ["epoch", "state_dict"] and data["epoch"] == 0
    state = data["state_dict"]
    assert list(state) == ["_model." + key for key, _, _ in rows]
    assert all(tuple(state["_model." + key].shape) == shape for key, shape, _ in rows)
    key = "feature_pyramid_extractor.convs.0.0.0.weight"
    np.testing.assert_array_equal(state["_model." + key].numpy(), hash_tensor(key, (32, 3, 3, 3)))


def test_checkpoint_loads_through_the_official_checkpoint_loader(tmp_path):
    from monosf.adapters.selfmonosf.checkpoint import load_checkpoint
    from monosf.adapters.selfmonosf_variants.flow_only import MonoSceneFlowFlowOnly

    rows = read_manifest(variant_dir("MonoSceneFlow_FlowOnly") / "manifest.tsv")
    path = write_hash_checkpoint(rows, tmp_path / "flow_only.ckpt")
    network = MonoSceneFlowFlowOnly()
    info = load_checkpoint(network, path)
    assert (info.layout, info.epoch) == ("official", 0)
    key = "context_networks.conv_sf.0.bias"
    np.testing.assert_array_equal(network.state_dict()[key].numpy(), hash_tensor(key, (2,)))
