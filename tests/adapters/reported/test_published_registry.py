"""The published-results registry: counts per table, hand-picked transcription checks, the paper's own
internal consistency, and the `monosf reported` dump."""

from __future__ import annotations

import csv
import io
import json

import pytest
from monosf.adapters import registry
from monosf.adapters.reported.published import load_published, method_slug, parse_published, published_values
from monosf.bench.cli import main
from monosf.metrics.errors import InputError

# Rows and numeric cells per table, counted by hand in the paper ("--" cells hold no number).
ROWS = {
    "table1": 4,
    "table2": 4,
    "table3": 4,
    "table4": 7,
    "table5": 7,
    "table6": 10,
    "table7": 10,
    "supp_grid": 24,
    "supp_decoder_split": 7,
}
CELLS = {
    "table1": 24,
    "table2": 16,
    "table3": 10,
    "table4": 34,  # 7 x 5, DF-Net has no runtime
    "table5": 35,
    "table6": 70,
    "table7": 19,
    "supp_grid": 144,
    "supp_decoder_split": 28,
}


def _cell(table: str, row: str, metric: str, dataset: str | None = None):
    matches = [
        v
        for v in published_values(table=table)
        if v.row == row and v.metric == metric and (dataset is None or v.dataset == dataset)
    ]
    assert len(matches) == 1, (table, row, metric, dataset, matches)
    return matches[0]


@pytest.mark.parametrize("table", sorted(ROWS))
def test_row_and_cell_counts(table):
    values = published_values(table=table)
    assert len({v.row for v in values}) == ROWS[table]
    assert len(values) == CELLS[table]


# (table, row, metric, dataset or None, value, flags that must be set)
SPOT = [
    ("table1", "no-aug", "abs_rel", None, 0.113, ()),
    ("table1", "camconv", "sq_rel", None, 1.089, ("bold",)),
    ("table1", "aug-camconv", "SF-all", None, 49.12, ()),
    ("table2", "basic", "D2-all", None, 51.33, ()),
    ("table2", "occ", "D1-all", None, 30.99, ("bold",)),
    ("table2", "3d-points", "Fl-all", None, 27.30, ()),
    ("table3", "depth-only", "D1-all", None, 27.59, ("bold",)),
    ("table3", "flow-only", "Fl-all", None, 24.27, ()),
    ("table3", "separate-decoders", "D2-all", None, 97.22, ()),
    ("table4", "epc", "SF-all", None, 60.97, ("parenthesised", "lower-bound")),
    ("table4", "self-mono-sf-ft", "D1-all", None, 2.89, ("parenthesised", "trained-on-eval-set")),
    ("table4", "mono-sf", "runtime", None, 41.0, ()),
    ("table4", "geonet", "Fl-all", None, 37.83, ()),
    ("table5", "sense", "D1-all", None, 2.22, ("bold",)),
    ("table5", "self-mono-sf-ft", "SF-all", None, 33.88, ()),
    ("table5", "drisf", "runtime", None, 0.75, ()),
    ("table6", "kitti-self-mono-sf", "rmse", None, 4.853, ("bold", "stereo-training")),
    ("table6", "eigen-glnet", "a3", None, 0.980, ("bold",)),
    ("table6", "eigen-epc", "sq_rel", None, 1.239, ("stereo-training",)),
    ("table6", "eigen-cc", "rmse", None, 5.326, ("gt-scaled",)),
    ("table7", "df-net", "Fl-all", "kitti-2015-test", 25.70, ()),
    ("table7", "lee", "Fl-all", "kitti-2015-train", 20.88, ()),
    ("table7", "unos", "Fl-epe", None, 5.58, ("bold",)),
    ("table7", "self-mono-sf", "Fl-epe", None, 7.51, ("stereo-training",)),
    ("supp_grid", "sm1-pt0.05", "Fl-epe", None, 7.057, ("bold",)),
    ("supp_grid", "sm200-pt0.1", "D2-all", None, 46.50, ()),
    ("supp_grid", "pt0.4-sm300", "D1-all", None, 31.97, ("bold",)),
    ("supp_grid", "pt0.005-sm0.1", "SF-all", None, 63.70, ()),
    ("supp_decoder_split", "split-context", "SF-all", None, 62.45, ()),
    ("supp_decoder_split", "split-last4", "Fl-all", None, 28.68, ()),
]


@pytest.mark.parametrize(("table", "row", "metric", "dataset", "value", "flags"), SPOT)
def test_spot_values(table, row, metric, dataset, value, flags):
    cell = _cell(table, row, metric, dataset)
    assert cell.value == value
    for flag in flags:
        assert flag in cell.flags


def test_missing_cells_have_no_line():
    # "--" in the paper: DF-Net's runtime, GeoNet's Table 7 F1-all, depth-only's D2-all.
    keys = {v.cell_key() for v in load_published()}
    assert ("table4", "df-net", "runtime", "kitti-2015-train") not in keys
    assert ("table7", "geonet", "Fl-all", "kitti-2015-train") not in keys
    assert ("table3", "depth-only", "D2-all", "kitti-2015-train") not in keys


def test_fine_tuned_runtime_is_not_parenthesised():
    assert not _cell("table4", "self-mono-sf-ft", "runtime").parenthesised


def test_printed_text_keeps_trailing_zeros():
    assert _cell("table4", "df-net", "D1-all").printed == "46.50"
    assert _cell("table3", "separate-decoders", "SF-all").printed == "100"


def test_repeated_grid_configurations_are_identical():
    grid = published_values(table="supp_grid")
    by_cell = {(v.row, v.metric): v.value for v in grid}
    repeats = {(v.row, v.repeats) for v in grid if v.repeats}
    assert {r for _, r in repeats} == {
        "sm1-pt0.005",
        "sm10-pt0.005",
        "sm10-pt0.2",
        "sm200-pt0.2",
        "sm10-pt0.4",
        "sm200-pt0.4",
    }
    for row, original in repeats:
        for metric in ("abs_rel", "Fl-epe", "D1-all", "D2-all", "Fl-all", "SF-all"):
            assert by_cell[(row, metric)] == by_cell[(original, metric)], (row, metric)


def test_main_model_numbers_agree_across_tables():
    # The paper reports the full model on KITTI SF training in five tables; the transcriptions must agree.
    places = [
        ("table1", "aug"),
        ("table2", "full"),
        ("table3", "single-decoder"),
        ("table4", "self-mono-sf"),
        ("supp_decoder_split", "single-decoder"),
    ]
    for metric, expected in (("D1-all", 31.25), ("D2-all", 34.86), ("Fl-all", 23.49), ("SF-all", 47.05)):
        assert [_cell(t, r, metric).value for t, r in places] == [expected] * len(places)
    assert _cell("table7", "self-mono-sf", "Fl-all", "kitti-2015-train").value == 23.49
    assert (
        _cell("table7", "self-mono-sf", "Fl-all", "kitti-2015-test").value
        == _cell("table5", "self-mono-sf", "Fl-all").value
    )
    assert (
        _cell("table7", "epc-pp", "Fl-all", "kitti-2015-train").value
        == _cell("table4", "epc-pp", "Fl-all").value
    )
    assert (
        _cell("table7", "unos", "Fl-all", "kitti-2015-test").value == _cell("table5", "unos", "Fl-all").value
    )
    for metric in ("D1-all", "D2-all", "Fl-all", "SF-all"):
        assert (
            _cell("table3", "separate-decoders", metric).value
            == _cell("supp_decoder_split", "separate-decoders", metric).value
        )


def test_every_method_has_a_reported_adapter():
    for value in load_published():
        spec = registry.get_spec(f"reported:{method_slug(value.method)}")
        assert spec.kind == "reported"
    assert registry.get_spec("reported:epc-pp").description.startswith(
        "Published numbers of EPC++ [Luo:2019:EPC]"
    )
    assert registry.get_spec("reported:unos").inputs == "stereo"
    assert registry.get_spec("reported:cc").task == "depth"


def test_reported_adapter_refuses_to_predict():
    with pytest.raises(InputError, match="published numbers only"):
        registry.create("reported:mono-sf")


def test_method_slug():
    assert method_slug("EPC++") == "epc-pp"
    assert method_slug("Liu et al.") == "liu-et-al"
    assert method_slug("Self-Mono-SF CAM-Convs") == "self-mono-sf-cam-convs"


HEADER = "table,row,method,metric,value,unit,source,dataset,group,settings,flags\n"


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("table4,x,M,D1-all,abc,%,k,kitti-2015-train,,,", "is not a number"),
        ("table9,x,M,D1-all,1,%,k,kitti-2015-train,,,", "unknown table"),
        ("table4,x,M,D1-all,1,%,k,kitti-2015-train,,,shiny", "unknown flag 'shiny'"),
        ("table4,x,M,D1-all,1,%,k,kitti-2015-train,,aug,", "not key=value"),
        ("table4,x,M,D1-all,1,%,k,kitti-2015-train,,", "expected 11 fields"),
    ],
)
def test_parse_rejects_bad_lines(line, message):
    with pytest.raises(InputError, match=message) as error:
        parse_published(HEADER + line + "\n", "bad.csv")
    assert str(error.value).startswith("bad.csv:2")


def test_parse_rejects_duplicate_cells():
    line = "table4,x,M,D1-all,1,%,k,kitti-2015-train,,,\n"
    with pytest.raises(InputError, match="duplicate cell"):
        parse_published(HEADER + line + line, "dup.csv")


def test_reported_command_csv(capsys):
    assert main(["reported", "--table", "4", "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert len(rows) == CELLS["table4"]
    assert list(rows[0])[:7] == ["table", "row", "method", "metric", "value", "unit", "source"]
    ft = [r for r in rows if r["row"] == "self-mono-sf-ft" and r["metric"] == "SF-all"]
    assert ft[0]["value"] == "7.53" and "parenthesised" in ft[0]["flags"].split(";")


def test_reported_command_json_all_tables(capsys):
    assert main(["reported", "--format", "json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert len(records) == sum(CELLS.values())
    epc = [r for r in records if r["table"] == "table4" and r["row"] == "epc" and r["metric"] == "SF-all"]
    assert epc[0]["value"] == 60.97 and epc[0]["flags"] == ["parenthesised", "lower-bound"]


def test_reported_command_bad_table_exits_2(capsys):
    assert main(["reported", "--table", "12"]) == 2
    assert "unknown table '12'" in capsys.readouterr().err
