"""The runner scores through the library functions the commands are layers over.

Its result folders are those of the commands run by hand on the cached predictions, byte for byte; a failure
while scoring is the scorer's own one-line error; depth rows on a KITTI 2015 folder score frame subsets and
shards (which merge into the single run exactly).
"""

from __future__ import annotations

import json

import pytest
from monosf.bench.cli import main
from monosf.bench.data.synthetic_scene import make_scene_flow_dataset

EXPERIMENT = """
id = "library_test"
title = "Runner through the library"
paper_label = "table:library-test"

[[columns]]
metric = "abs_rel"
header = "Abs Rel"
run = "depth"

[[rows]]
id = "constant"
label = "Constant disparity"
data = "kitti-2015-train"
[rows.runs.depth]
adapter = "constant-disparity"
protocol = "kitti-2015"
options = { value = 12.0 }
[rows.runs.sceneflow]
adapter = "constant-disparity"
protocol = "devkit"
options = { value = 12.0 }
"""


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("library")
    data = root / "data"
    make_scene_flow_dataset(data, n_frames=4, height=64, width=208, seed=2)
    experiment = root / "library_test.toml"
    experiment.write_text(EXPERIMENT)
    return data, experiment


def _run(data, experiment, results, *extra):
    return main(
        ["run", str(experiment), "--data", f"kitti-2015-train={data}", "--results", str(results), *extra]
    )


def _result(results, run):
    return results / "library_test" / "constant" / run


def test_runner_results_are_the_commands_results(dataset, tmp_path, capsys):
    data, experiment = dataset
    results = tmp_path / "results"
    assert _run(data, experiment, results) == 0
    assert "constant/depth" in capsys.readouterr().out
    scene_flow = _result(results, "sceneflow")
    document = json.loads((scene_flow / "metrics.json").read_text())
    entry = results / ".cache" / "predictions" / document["provenance"]["prediction_cache_key"]

    assert main(["score", str(data), str(entry), "--out", str(tmp_path / "score"), "--quiet"]) == 0
    for name in ("per_frame.csv", "table.md", "table.tex", "inputs.sha256", "devkit/stats_disp_occ_0.txt"):
        assert (scene_flow / name).read_bytes() == (tmp_path / "score" / name).read_bytes(), name
    by_hand = json.loads((tmp_path / "score" / "metrics.json").read_text())
    assert {k: v for k, v in document["metrics"].items() if k != "runtime"} == by_hand["metrics"]

    depth = json.loads((_result(results, "depth") / "metrics.json").read_text())
    score_depth = ["score-depth", str(data), str(entry), "--protocol", "kitti-2015", "--pred-format", "npz"]
    assert main([*score_depth, "--out", str(tmp_path / "d")]) == 0
    capsys.readouterr()
    direct = json.loads((tmp_path / "d" / "metrics.json").read_text())
    assert {k: v for k, v in depth["metrics"].items() if k != "runtime"} == direct["metrics"]
    assert (_result(results, "depth") / "per_frame.csv").read_bytes() == (
        tmp_path / "d" / "per_frame.csv"
    ).read_bytes()
    # recorded as the command would record it
    assert depth["provenance"]["arguments"]["command"] == "score-depth"
    assert depth["provenance"]["arguments"]["protocol"] == "kitti-2015"


def test_kitti_2015_depth_rows_score_subsets_and_shards_merge_exactly(dataset, tmp_path, capsys):
    data, experiment = dataset
    assert _run(data, experiment, tmp_path / "single") == 0
    assert _run(data, experiment, tmp_path / "subset", "--frames", "1-2") == 0
    assert _run(data, experiment, tmp_path / "sharded", "--shard", "1/2") == 0
    assert _run(data, experiment, tmp_path / "sharded", "--shard", "2/2") == 0
    assert main(["run", str(experiment), "--results", str(tmp_path / "sharded"), "--merge-shards"]) == 0
    capsys.readouterr()

    subset = json.loads((_result(tmp_path / "subset", "depth") / "metrics.json").read_text())
    assert subset["frames"] == ["000001", "000002"]
    single_rows = (_result(tmp_path / "single", "depth") / "per_frame.csv").read_text().splitlines()
    subset_rows = (_result(tmp_path / "subset", "depth") / "per_frame.csv").read_text().splitlines()
    assert subset_rows == [single_rows[0], *single_rows[2:4]]

    for run in ("depth", "sceneflow"):
        single, merged = _result(tmp_path / "single", run), _result(tmp_path / "sharded", run)
        assert (merged / "per_frame.csv").read_bytes() == (single / "per_frame.csv").read_bytes(), run
        a, b = (json.loads((d / "metrics.json").read_text())["metrics"] for d in (single, merged))
        assert {k: v for k, v in a.items() if k != "runtime"} == {
            k: v for k, v in b.items() if k != "runtime"
        }


def test_a_scoring_failure_is_the_scorers_own_line(dataset, tmp_path, capsys):
    data, experiment = dataset
    broken = tmp_path / "data"
    broken.mkdir()
    for folder in data.iterdir():
        if folder.is_dir():
            (broken / folder.name).mkdir()
            for file in folder.iterdir():
                (broken / folder.name / file.name).symlink_to(file)
    gt = broken / "disp_occ_0" / "000002_10.png"
    gt.unlink()
    gt.write_bytes(b"not a png")
    results = tmp_path / "results"
    assert _run(broken, experiment, results) == 2
    err = capsys.readouterr().err
    assert err == f"monosf run: error: {gt}: not a readable PNG (corrupt or truncated; not a PNG file)\n"
    entries = results / ".cache" / "results"
    assert not entries.exists() or list(entries.iterdir()) == []  # no entry, no staging folder
