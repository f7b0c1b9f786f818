"""``monosf check`` and the ``monosf_check`` fixture refuse non-finite figures (NaN, +-inf) as unreadable input.

The files are real ``metrics.json`` written by ``monosf score``, with one figure replaced in the text.
"""

from __future__ import annotations

import json
import math

import pytest
from monosf.bench.cli import main
from monosf.bench.gate.regression import compare_metrics
from monosf.metrics.errors import InputError

from tests.example_data import write_example

# JSON text a figure is replaced with, and how the message shows it.
BAD_FIGURES = {
    "NaN": "nan",
    "Infinity": "inf",
    "-Infinity": "-inf",
    "1e999": "inf",  # overflows to inf when read
    "-1e400": "-inf",
    "1" + "0" * 400: "an integer of 401 digits",  # beyond float range
}


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    root = tmp_path_factory.mktemp("check")
    gt, pred = write_example(root / "data", n_frames=2, height=30, width=80, seed=2)
    assert main(["score", str(gt), str(pred), "--out", str(root / "score"), "--quiet"]) == 0
    return (root / "score" / "metrics.json").read_text()


def _with_figure(text: str, metric: str, literal: str) -> str:
    document = json.loads(text)
    value = document["metrics"][metric]
    needle = f'"{metric}": {json.dumps(value)}'
    assert needle in text
    return text.replace(needle, f'"{metric}": {literal}', 1)


@pytest.mark.parametrize("side", ["result", "baseline"])
@pytest.mark.parametrize("literal", sorted(BAD_FIGURES))
def test_non_finite_figure_is_unreadable_input(result, tmp_path, capsys, side, literal):
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(result)
    bad.write_text(_with_figure(result, "D1-all", literal))
    files = (bad, good) if side == "result" else (good, bad)
    assert main(["check", str(files[0]), "--baseline", str(files[1])]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err == (
        f"monosf check: error: {bad}: metric 'D1-all' is {BAD_FIGURES[literal]}, expected a finite number or null"
    )
    assert "OK" not in captured.out and "FAIL" not in captured.out


def test_the_same_files_with_finite_figures_pass(result, tmp_path, capsys):
    path = tmp_path / "metrics.json"
    path.write_text(result)
    assert main(["check", str(path), "--baseline", str(path)]) == 0
    null = tmp_path / "null.json"
    null.write_text(_with_figure(result, "D1-all", "null"))  # null stays "no figure", as before
    assert main(["check", str(null), "--baseline", str(path), "--allow-missing"]) == 0


def test_a_non_finite_figure_in_a_metric_the_other_file_lacks_is_refused_too(result, tmp_path, capsys):
    document = json.loads(result)
    document["metrics"]["custom-score"] = math.inf
    bad = tmp_path / "extra.json"
    bad.write_text(json.dumps(document))  # Python writes the Infinity literal
    good = tmp_path / "good.json"
    good.write_text(result)
    assert main(["check", str(bad), "--baseline", str(good)]) == 2
    assert "metric 'custom-score' is inf" in capsys.readouterr().err


def test_fixture_refuses_non_finite_figures_in_files_and_dicts(result, tmp_path, monosf_check):
    good = tmp_path / "good.json"
    good.write_text(result)
    bad = tmp_path / "bad.json"
    bad.write_text(_with_figure(result, "SF-all", "NaN"))
    with pytest.raises(InputError, match=rf"^{bad}: metric 'SF-all' is nan"):
        monosf_check(bad, good)
    metrics = json.loads(result)["metrics"]
    with pytest.raises(InputError, match="monosf_check baseline: metric 'D1-all' is inf"):
        monosf_check(good, {**metrics, "D1-all": math.inf})
    with pytest.raises(InputError, match="monosf_check result: metric 'D1-all' is -inf"):
        monosf_check({"metrics": {**metrics, "D1-all": -math.inf}}, good)
    assert monosf_check(good, good).passed


def test_compare_metrics_refuses_non_finite_figures():
    with pytest.raises(InputError, match="result: metric 'D1-all' is nan"):
        compare_metrics({"D1-all": math.nan}, {"D1-all": 5.0})
    with pytest.raises(InputError, match="baseline: metric 'a1' is inf"):
        compare_metrics({"a1": 0.9}, {"a1": math.inf})
