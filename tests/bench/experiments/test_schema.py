"""Experiment definitions: they load, they agree with the published-results registry row for row and
cell for cell, and bad files fail with the file and key named."""

from __future__ import annotations

import pytest
from monosf.adapters import registry
from monosf.adapters.reported.published import load_published, method_slug
from monosf.bench.experiments import builtin_ids, load_all, load_experiment, load_experiment_file
from monosf.metrics.errors import InputError

# Adapter names of the runnable models (issue 4); rows of other papers use reported:<slug>.
MODEL_ADAPTERS = {
    "selfmonosf",
    "selfmonosf-camconv",
    "selfmonosf-flow-only",
    "selfmonosf-disp-only",
    *(f"selfmonosf-split-last{k}" for k in range(1, 6)),
    "selfmonosf-split-context",
    "monodepth-resnet18",
    "monodepth-resnet18-camconv",
}


def test_shipped_experiments_in_paper_order():
    assert builtin_ids() == [f"table{n}" for n in range(1, 8)] + ["supp_grid", "supp_decoder_split"]
    assert load_experiment("4").id == "table4"
    assert load_experiment("8").id == "supp_grid" and load_experiment("9").id == "supp_decoder_split"


def test_registry_rows_and_experiment_rows_are_the_same():
    registry_rows = {(v.table, v.row) for v in load_published()}
    experiment_rows = {(e.id, r.id) for e in load_all() for r in e.rows}
    assert registry_rows == experiment_rows


def test_every_registry_cell_is_an_experiment_cell():
    cells = {}
    for experiment in load_all():
        for row in experiment.rows:
            for column in experiment.columns:
                key = (experiment.id, row.id, column.metric, experiment.cell_dataset(row, column))
                assert key not in cells, f"two columns of {experiment.id} map to {key}"
                cells[key] = (row, column)
    for value in load_published():
        assert value.cell_key() in cells, value.cell_key()


def test_groups_settings_and_reported_adapters_agree_with_the_registry():
    experiments = {e.id: e for e in load_all()}
    for value in load_published():
        row = experiments[value.table].row(value.row)
        assert row.group == value.group, value.cell_key()
        assert row.settings == dict(value.settings), value.cell_key()
        if row.adapter is not None:
            assert row.adapter == f"reported:{method_slug(value.method)}", value.cell_key()


def test_adapters_named_by_rows_exist_or_are_the_issue_4_models():
    for experiment in load_all():
        for row in experiment.rows:
            if row.adapter is not None:
                assert registry.get_spec(row.adapter).kind == "reported"
            for run in row.runs.values():
                assert run.adapter in MODEL_ADAPTERS, (experiment.id, row.id, run.adapter)


def test_checkpoints_use_the_official_archive_names():
    checkpoints = {
        run.checkpoint for e in load_all() for r in e.rows for run in r.runs.values() if run.checkpoint
    }
    assert "full_model_kitti/checkpoint_kitti_split.ckpt" in checkpoints
    assert "abl1_monosf_augmentation/checkpoint_base.ckpt" in checkpoints
    for checkpoint in checkpoints:
        folder, _, name = checkpoint.partition("/")
        assert folder.startswith(("full_model_", "abl1_", "abl2_", "abl3_")) and name.endswith(".ckpt"), (
            checkpoint
        )


def test_cells_resolve_to_runs_and_datasets():
    table7 = load_experiment("table7")
    ours = table7.row("self-mono-sf")
    test_column = [c for c in table7.columns if c.id == "test-Fl-all"][0]
    assert table7.run_for(ours, test_column).protocol == "devkit"
    assert table7.cell_dataset(table7.row("lai"), test_column) == "kitti-2015-test"
    table1 = load_experiment("table1")
    abs_rel = table1.columns[0]
    assert table1.run_for(table1.row("camconv"), abs_rel).adapter == "monodepth-resnet18-camconv"
    grid = load_experiment("supp_grid")
    assert grid.rows[0].runs["sceneflow"].checkpoint is None and grid.rows[0].runs["sceneflow"].unreleased


GOOD = """
id = "mini"
title = "t"
paper_label = "table:x"
[[columns]]
metric = "D1-all"
header = "D1-all"
[[rows]]
id = "a"
label = "A"
data = "kitti-2015-train"
[rows.runs.sceneflow]
adapter = "selfmonosf"
checkpoint = "full_model_kitti/checkpoint_kitti_split.ckpt"
protocol = "selfmonosf"
"""


def _write(tmp_path, text, name="mini.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_minimal_file_loads(tmp_path):
    experiment = load_experiment_file(_write(tmp_path, GOOD))
    assert experiment.rows[0].runs["sceneflow"].data == "kitti-2015-train"
    assert experiment.columns[0].delta and experiment.bold == "table"


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('protocol = "selfmonosf"', 'protocol = "eyeball"', "protocol 'eyeball' is not one of"),
        ('data = "kitti-2015-train"', 'data = "kitti-2012"', "data 'kitti-2012' is not one of"),
        ('header = "D1-all"', 'header = "D1-all"\ncolour = "red"', "unknown key 'colour'"),
        (
            'checkpoint = "full_model_kitti/checkpoint_kitti_split.ckpt"',
            'checkpoint = "full_model_kitti/checkpoint_kitti_split.ckpt"\nunreleased = "why"',
            "not both",
        ),
        ('adapter = "selfmonosf"', 'adapter = "reported:epc"', "cannot be a run"),
        ('metric = "D1-all"', "metric = 3", "key 'metric' must be str"),
        ('id = "a"', 'id = "a"\nadapter = "reported:epc"', "either 'adapter'"),
        ('header = "D1-all"', 'header = "D1-all"\nrun = "depth"', "names run 'depth', which no row has"),
    ],
)
def test_bad_files_name_the_file_and_key(tmp_path, old, new, message):
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(InputError, match=message) as error:
        load_experiment_file(path)
    assert str(path) in str(error.value)


def test_bad_toml_and_wrong_id(tmp_path):
    with pytest.raises(InputError, match="not valid TOML"):
        load_experiment_file(_write(tmp_path, "id = ", "broken.toml"))
    with pytest.raises(InputError, match="differs from the file name"):
        load_experiment_file(_write(tmp_path, GOOD, "other.toml"))
    with pytest.raises(InputError, match="cannot read"):
        load_experiment_file(tmp_path / "missing.toml")
    with pytest.raises(InputError, match="unknown experiment"):
        load_experiment("table99")
