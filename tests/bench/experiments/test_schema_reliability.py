"""Experiment files: an unknown metric in a column and a non-UTF-8 file are refused at load, one line."""

from __future__ import annotations

import pytest
from monosf.bench.cli import main
from monosf.bench.experiments import load_all, load_experiment_file
from monosf.metrics.directions import direction, known_metrics
from monosf.metrics.errors import InputError

GOOD = """
id = "mini"
title = "t"
paper_label = "table:x"
[[columns]]
metric = "{metric}"
header = "h"
[[rows]]
id = "a"
label = "A {label}"
data = "kitti-2015-train"
[rows.runs.sceneflow]
adapter = "folder"
protocol = "devkit"
"""


def _write(tmp_path, metric="D1-all", label="", encoding="utf-8"):
    path = tmp_path / "mini.toml"
    path.write_bytes(GOOD.format(metric=metric, label=label).encode(encoding))
    return path


@pytest.mark.parametrize(
    ("metric", "suggestion"),
    [
        ("D1_all", "'D1-all'"),
        ("d1-all", "'D1-all'"),
        ("SF-al", "'SF-all'"),
        ("Fl-all-noc ", "'Fl-all-noc'"),
        ("abs-rel", "'abs_rel'"),
        ("rmse-log", "'rmse_log'"),
        ("delta1", None),
        ("D3-all", "'D2-all' or 'D1-all' or 'SF-all'"),
    ],
)
def test_unknown_metric_is_refused_with_a_suggestion(tmp_path, metric, suggestion):
    path = _write(tmp_path, metric)
    with pytest.raises(InputError) as error:
        load_experiment_file(path)
    message = str(error.value)
    assert message.startswith(f"{path}: columns[0]: unknown metric {metric!r}")
    if suggestion:
        assert f"did you mean {suggestion}" in message
    else:
        assert "did you mean" not in message
    assert "known: " in message and "\n" not in message


def test_every_known_metric_loads_and_the_shipped_tables_use_known_ones(tmp_path):
    for metric in known_metrics():
        assert direction(metric) is not None
        load_experiment_file(_write(tmp_path, metric))
    for experiment in load_all():
        assert all(direction(column.metric) is not None for column in experiment.columns)


def test_cli_refuses_an_unknown_metric_in_one_line(tmp_path, capsys):
    path = _write(tmp_path, "D1-alll")
    out = tmp_path / "tables"
    assert main(["tables", "--table", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown metric 'D1-alll'; did you mean 'D1-all'" in err
    assert not out.exists()


@pytest.mark.parametrize("encoding", ["latin-1", "utf-16", "cp1252"])
def test_non_utf8_file_is_one_line(tmp_path, capsys, encoding):
    path = _write(tmp_path, label="Müller Café", encoding=encoding)
    with pytest.raises(InputError, match=rf"^{path}: not UTF-8 text \(byte 0x[0-9a-f]{{2}} at offset \d+\)"):
        load_experiment_file(path)
    for argv in (
        ["tables", "--table", str(path)],
        ["run", str(path), "--results", str(tmp_path / "results")],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"{path}: not UTF-8 text" in err, err
    assert not (tmp_path / "results").exists()


def test_the_same_text_in_utf8_loads(tmp_path):
    experiment = load_experiment_file(_write(tmp_path, label="Müller Café"))
    assert experiment.rows[0].label == "A Müller Café"
