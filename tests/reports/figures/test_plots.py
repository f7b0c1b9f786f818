"""Figures from real score outputs: the synthetic scene predicted by the OpenCV baselines and scored with
``monosf score --error-maps`` (and through ``monosf run`` for runtimes). Figures are checked to be PNGs of
their figure size; what they show is checked on the numbers they are drawn from."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from monosf.bench.cli import main
from monosf.bench.data.synthetic_scene import make_scene_flow_dataset
from monosf.metrics.kitti_folder import FolderScore
from monosf.reports.figures import error_maps, plots
from monosf.reports.figures.plot_set import write_plots

EXPERIMENT = """
id = "plots_test"
title = "Plots test"
paper_label = "none"

[[columns]]
metric = "SF-all"
header = "SF-all"

[[rows]]
id = "stereo"
label = "OpenCV stereo"
data = "synthetic"
[rows.runs.sceneflow]
adapter = "opencv-stereo"
protocol = "devkit"

[[rows]]
id = "zero"
label = "Zero flow"
data = "synthetic"
[rows.runs.sceneflow]
adapter = "zero-flow"
protocol = "devkit"
"""


@pytest.fixture(scope="module")
def scored(tmp_path_factory):
    """{adapter: score folder} for opencv-stereo (with error maps) and zero-flow (without), 2 frames."""
    root = tmp_path_factory.mktemp("plots")
    data = root / "data"
    make_scene_flow_dataset(data, n_frames=2, height=64, width=208, seed=3)
    out = {"data": data}
    for adapter, extra in (("opencv-stereo", ["--error-maps"]), ("zero-flow", [])):
        pred, score = root / f"pred-{adapter}", root / f"score-{adapter}"
        assert main(["predict", "--adapter", adapter, "--data", str(data), "--out", str(pred)]) == 0
        assert main(["score", str(data), str(pred), "--out", str(score), "--quiet", *extra]) == 0
        out[adapter] = score
    return out


@pytest.fixture(scope="module")
def runner_results(scored, tmp_path_factory):
    """``monosf run`` of the two baselines with --error-maps: {row id: result folder}."""
    root = tmp_path_factory.mktemp("plots-run")
    experiment = root / "plots_test.toml"
    experiment.write_text(EXPERIMENT)
    args = [
        "run",
        str(experiment),
        "--data",
        f"synthetic={scored['data']}",
        "--results",
        str(root / "results"),
    ]
    assert main([*args, "--error-maps"]) == 0
    return {row: root / "results" / "plots_test" / row / "sceneflow" for row in ("stereo", "zero")}


def png_size(path) -> tuple[int, int]:
    """(width, height) of a PNG file, after checking its signature and that it decodes."""
    with open(path, "rb") as handle:
        assert handle.read(8) == b"\x89PNG\r\n\x1a\n", path
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    assert image is not None and image.size > 0, path
    return image.shape[1], image.shape[0]


def test_per_frame_rates_from_hand_made_counts():
    counts = np.zeros((2, 12), dtype=np.int64)
    counts[0, 8], counts[0, 9] = 3, 12  # err_all, px_all: 25 %
    devkit = FolderScore("devkit", ["000000", "000001"], {"disp_occ_0": counts}, True, {})
    rates = plots.per_frame_outlier_rates(devkit)
    assert list(rates) == ["D1-all"]
    assert rates["D1-all"][0] == 25.0 and np.isnan(rates["D1-all"][1])  # frame without GT pixels
    paper = FolderScore("selfmonosf", ["a", "b"], {"Fl": np.array([[1, 8], [4, 4]])}, True, {})
    assert plots.per_frame_outlier_rates(paper)["Fl-all"].tolist() == [12.5, 100.0]


def test_per_frame_rates_are_the_per_frame_csv_figures(scored):
    result = plots.load_score_result(scored["opencv-stereo"])
    rates = plots.per_frame_outlier_rates(result.score)
    assert list(rates) == ["D1-all", "D2-all", "Fl-all", "SF-all"]
    with open(scored["opencv-stereo"] / "per_frame.csv") as handle:
        rows = list(csv.DictReader(handle))
    for metric, (benchmark, _) in plots.OUTLIER_METRICS.items():
        expected = [float(row[f"{benchmark}:all"]) for row in rows]
        # the CSV holds the devkit's float32 ratio, the plot the float64 one
        assert rates[metric] == pytest.approx(expected, abs=1e-6)
    assert set(plots.per_frame_outlier_rates(plots.load_score_result(scored["zero-flow"]).score)) == {
        "Fl-all"
    }


def test_outlier_figures_are_pngs_of_their_figure_size(scored, tmp_path):
    stereo = plots.load_score_result(scored["opencv-stereo"], "OpenCV stereo")
    zero = plots.load_score_result(scored["zero-flow"], "zero flow")
    # 4 metric panels of 3.2 x 3.4 in at 100 dpi; a flow-only result has one panel.
    assert png_size(plots.plot_outlier_bars(stereo, tmp_path / "bars.png")) == (1280, 340)
    assert png_size(plots.plot_outlier_bars(zero, tmp_path / "bars_zero.png")) == (320, 340)
    assert png_size(plots.plot_outlier_histograms([stereo, zero], tmp_path / "hist.png")) == (1360, 400)


def test_error_map_and_flow_figures_are_pngs(scored, tmp_path):
    stereo = plots.load_score_result(scored["opencv-stereo"], "OpenCV stereo")
    width, height = png_size(plots.plot_error_maps(stereo, "000001", tmp_path / "maps.png"))
    # input image + three error images + colour scale, stacked: taller than wide
    assert width == 650 and height > 2 * width / 3
    width, height = png_size(plots.plot_flow_colour(stereo, "000000", tmp_path / "flow.png"))
    assert width == 850 and 200 < height < 800


def test_error_maps_need_the_scorer_images_and_a_scored_frame(scored, tmp_path):
    zero = plots.load_score_result(scored["zero-flow"])
    with pytest.raises(plots.InputError, match="score with --error-maps"):
        plots.plot_error_maps(zero, "000000", tmp_path / "x.png")
    with pytest.raises(plots.InputError, match="frame '000009' was not scored"):
        plots.plot_flow_colour(zero, "000009", tmp_path / "x.png")


def test_colour_wheel_is_the_legend_of_the_flow_colour_coding():
    wheel = plots.colour_wheel(10.0, size=21)  # grid step 1 px, centre (10, 10) = flow (0, 0)
    assert wheel[10, 10].tolist() == [255, 255, 255]  # no motion: zero saturation
    assert wheel[0, 0].tolist() == [255, 255, 255]  # |(-10, -10)| > 10: outside the disc
    for (row, col), (u, v) in {(10, 20): (10.0, 0.0), (20, 10): (0.0, 10.0), (10, 5): (-5.0, 0.0)}.items():
        colour = error_maps.flow_colour(np.array([[[u, v]]]), 10.0)[0, 0]
        assert wheel[row, col].tolist() == colour.tolist()
    assert wheel[10, 20].tolist() == [255, 0, 0]  # rightwards at full magnitude: pure red


def test_runtime_chart_from_runner_results(runner_results, tmp_path):
    results = [plots.load_score_result(path, row) for row, path in runner_results.items()]
    assert all(r.runtime is not None and r.runtime > 0 for r in results)
    entries = [plots.RuntimeEntry(r.label, r.runtime) for r in results]
    width, height = png_size(plots.plot_runtime(entries, tmp_path / "runtime.png", reference="stereo"))
    assert (width, height) == (800, 250)
    with pytest.raises(plots.InputError, match="reference 'nope'"):
        plots.plot_runtime(entries, tmp_path / "x.png", reference="nope")


def test_runner_error_maps_option_gives_results_the_scorer_images(runner_results, scored, tmp_path):
    stereo = runner_results["stereo"]
    assert sorted(p.name for p in (stereo / "error_maps").iterdir()) == [
        "colour_disp_0", "colour_disp_1", "colour_flow", "errors_disp_0", "errors_disp_1", "errors_flow"
    ]  # fmt: skip
    # the same images as `monosf score --error-maps` of the same predictions
    direct = scored["opencv-stereo"] / "error_maps" / "errors_disp_0" / "000000_10.png"
    assert (stereo / "error_maps" / "errors_disp_0" / "000000_10.png").read_bytes() == direct.read_bytes()


def test_write_plots_draws_what_each_result_allows(scored, runner_results, tmp_path):
    results = [
        plots.load_score_result(scored["opencv-stereo"], "stereo (score)"),
        plots.load_score_result(scored["zero-flow"], "zero (score)"),
        plots.load_score_result(runner_results["stereo"], "stereo (run)", name="run-stereo"),
    ]
    done = write_plots(results, tmp_path, frames="1", runtime_reference="stereo (run)")
    names = sorted(p.name for p in done.files)
    assert names == [
        "error_maps_run-stereo_000001.png",
        "error_maps_stereo_score_000001.png",
        "flow_run-stereo_000001.png",
        "flow_stereo_score_000001.png",
        "flow_zero_score_000001.png",
        "outliers_histogram.png",
        "outliers_run-stereo.png",
        "outliers_stereo_score.png",
        "outliers_zero_score.png",
        "runtime.png",  # only the runner result has a runtime
    ]
    assert done.notes == [
        f"zero (score): no error maps figure ({scored['zero-flow']}/error_maps: no error images of frame "
        "000001 (score with --error-maps))"
    ]
    for path in done.files:
        png_size(path)


def test_plots_command(scored, tmp_path, capsys):
    out = tmp_path / "figures"
    args = ["plots", str(scored["opencv-stereo"]), str(scored["zero-flow"]), "--out", str(out)]
    assert main([*args, "--label", "stereo", "--label", "zero"]) == 0
    printed = capsys.readouterr().out
    assert "note: zero: no error maps figure" in printed
    assert "wrote 6 figure(s)" in printed  # 2 bars, histogram, stereo error maps, 2 flow figures
    assert (out / "error_maps_stereo_000000.png").is_file()
    assert main([*args, "--label", "only-one"]) == 2
    assert "--label given 1 time(s) for 2 result folder(s)" in capsys.readouterr().err
    assert main(["plots", "--out", str(out)]) == 2
    assert main(["plots", "--out", str(out), "--bench", str(scored["zero-flow"] / "metrics.json")]) == 2
    assert "not a `monosf bench` result" in capsys.readouterr().err


def test_runtime_chart_from_a_monosf_bench_json(scored, tmp_path, capsys):
    bench_json = tmp_path / "bench.json"
    # a subprocess: `monosf bench` pins threads and CPU affinity for its whole process
    args = [
        sys.executable,
        "-m",
        "monosf.bench.cli",
        "bench",
        "opencv-flow",
        "zero-flow",
        "--data",
        str(scored["data"]),
    ]
    completed = subprocess.run(
        [*args, "--warmup", "1", "--no-floor", "--json", str(bench_json)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr[-2000:]
    document = json.loads(bench_json.read_text())
    entries = plots.runtime_entries_from_bench(bench_json)
    assert [e.label for e in entries] == ["opencv-flow (bench, 2 threads)", "zero-flow (bench, 2 threads)"]
    assert [(e.seconds, e.iqr) for e in entries] == [
        (r["forward_median_s"], r["forward_iqr_s"]) for r in document["results"]
    ]
    out = tmp_path / "figures"
    assert main(["plots", "--bench", str(bench_json), "--out", str(out)]) == 0
    assert "wrote 1 figure(s)" in capsys.readouterr().out
    assert png_size(out / "runtime.png") == (800, 250)
