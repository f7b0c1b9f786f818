"""Registry entries of the ablation variants and the named configurations of the paper's ablation tables."""

from __future__ import annotations

import pytest
from monosf.adapters import registry
from monosf.adapters.selfmonosf_variants.configurations import (
    CONFIGURATIONS,
    FULL_MODEL_KITTI,
    get_configuration,
)
from monosf.adapters.selfmonosf_variants.specs import SPECS
from monosf.metrics.errors import InputError

EXPECTED_NAMES = {
    "selfmonosf-camconv": "scene-flow",
    "selfmonosf-flow-only": "flow",
    "selfmonosf-disp-only": "depth",
    "selfmonosf-split-context": "scene-flow",
    **{f"selfmonosf-split-last{k}": "scene-flow" for k in range(1, 6)},
    "monodepth-resnet18": "depth",
    "monodepth-resnet18-camconv": "depth",
}


def test_every_variant_is_registered_with_its_task_and_official_checkpoints():
    available = registry.available()
    assert {spec.name for spec in SPECS} == set(EXPECTED_NAMES)
    for name, task in EXPECTED_NAMES.items():
        spec = available[name]
        assert (spec.kind, spec.task, spec.needs_checkpoint) == ("model", task, True)
        assert spec.checkpoints and all(c.endswith(".ckpt") and c.startswith("abl") for c in spec.checkpoints)
        assert callable(registry.resolve_factory(spec.factory))
    assert available["selfmonosf-split-last3"].checkpoints == (
        "abl3_monosf_decoder_split/checkpoint_split_last3.ckpt",
    )
    assert (
        available["monodepth-resnet18"].checkpoints[0] == "abl1_monodepth_augmentation/checkpoint_basic.ckpt"
    )


def test_a_variant_without_checkpoint_or_with_an_unknown_option_is_refused():
    with pytest.raises(InputError, match="needs --checkpoint"):
        registry.create("selfmonosf-camconv")
    with pytest.raises(InputError, match="has no option 'warp_mask_threshold'"):
        registry.create("monodepth-resnet18", checkpoint="x.ckpt", warp_mask_threshold=0.999)


def test_every_configuration_names_a_registered_adapter_and_a_checkpoint_it_is_meant_for():
    available = registry.available()
    variants = {spec.name for spec in SPECS}
    names = [c.name for c in CONFIGURATIONS]
    assert len(names) == len(set(names))
    for configuration in CONFIGURATIONS:
        spec = available[configuration.adapter]  # KeyError = unregistered adapter
        if configuration.adapter in variants:
            assert configuration.checkpoint in spec.checkpoints, configuration.name
        elif configuration.checkpoint == FULL_MODEL_KITTI:
            # The main model's spec names its released checkpoints by file name.
            assert FULL_MODEL_KITTI.rsplit("/", 1)[1] in spec.checkpoints, configuration.name
        else:  # loss / augmentation ablations: the main architecture with an ablation-archive checkpoint
            assert configuration.adapter == "selfmonosf", configuration.name
            assert configuration.checkpoint.startswith(("abl1_monosf_augmentation/", "abl2_monosf_loss/"))


def test_configurations_cover_the_ablation_tables():
    rows = {}
    for configuration in CONFIGURATIONS:
        rows.setdefault(configuration.table, []).append(configuration)
    # Table 1: 4 depth + 4 scene-flow models; Table 2: 4 losses; Table 3: 4 models; Table 9: 7 decoders.
    assert {table: len(items) for table, items in rows.items()} == {"1": 8, "2": 4, "3": 4, "9": 7}
    assert get_configuration("abl2-loss-basic").checkpoint == "abl2_monosf_loss/checkpoint_basic.ckpt"
    assert get_configuration("abl2-loss-basic").adapter == "selfmonosf"
    assert get_configuration("abl3-separate-decoders").adapter == "selfmonosf-split-last5"


def test_configuration_resolves_its_checkpoint_under_a_checkpoint_dir(tmp_path):
    configuration = get_configuration("abl1-depth-cc")
    with pytest.raises(
        InputError, match="checkpoint_cc.ckpt: checkpoint of configuration 'abl1-depth-cc' not found"
    ):
        configuration.checkpoint_path(tmp_path)
    target = tmp_path / "abl1_monodepth_augmentation" / "checkpoint_cc.ckpt"
    target.parent.mkdir()
    target.write_bytes(b"")
    assert configuration.checkpoint_path(tmp_path) == target
    with pytest.raises(InputError, match="unknown configuration 'abl4-x'"):
        get_configuration("abl4-x")


@pytest.mark.parametrize("table", ["1", "2", "3", "9"])
def test_configurations_agree_with_the_experiment_files(table):
    # bench/experiments/*.toml were written independently from the paper and the eval scripts: the same
    # (adapter, checkpoint) pairs must come out of both for every ablation table.
    from monosf.bench.experiments import load_experiment

    experiment = load_experiment(table)
    runs = {(run.adapter, run.checkpoint) for row in experiment.rows for run in row.runs.values()}
    ours = {(c.adapter, c.checkpoint) for c in CONFIGURATIONS if c.table == table}
    assert runs == ours
