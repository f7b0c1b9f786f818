"""The weight-free baselines, end to end through ``monosf predict`` on the three real KITTI frames.

Outlier rates here are computed in the test from the GT PNGs (KITTI rule: error > 3 px and > 5 %),
only over pixels where the prediction is valid ("est"), so they do not depend on the main scorer.
"""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
from monosf.adapters import registry
from monosf.adapters.base import FramePair
from monosf.adapters.baselines.opencv_stereo import auto_num_disparities, sample_through_flow
from monosf.bench.cli import main
from monosf.bench.data.synthetic_scene import make_scene_flow_dataset
from monosf.metrics.io import kitti_png
from monosf.metrics.io.calib import intrinsics

from tests.conftest import shared_path

FRAMES = ("000002", "000003", "000007")


def predict(adapter: str, data, out, *extra: str) -> int:
    """``monosf predict --adapter ADAPTER --data DATA --out OUT [extra...]``; returns the exit code."""
    return main(["predict", "--adapter", adapter, "--data", str(data), "--out", str(out), *extra])


def kitti_training():
    return shared_path("kitti", "scene_flow_2015", "training")


def outliers(err: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """KITTI outlier rule on float32 errors, ratio compared in float64."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return (err > 3) & ((err / reference).astype(np.float64) > 0.05)


def disparity_rate(gt_dir, pred_dir, gt_name: str, pred_name: str) -> tuple[float, float]:
    """(pooled outlier rate over GT & prediction valid pixels, density = share of GT pixels predicted)."""
    bad = count = gt_total = 0
    for frame in FRAMES:
        gt, gt_valid = kitti_png.read_disparity(gt_dir / gt_name / f"{frame}_10.png")
        est, est_valid = kitti_png.read_disparity(pred_dir / pred_name / f"{frame}_10.png")
        both = gt_valid & est_valid
        bad += int(outliers(np.abs(gt - est), np.abs(gt))[both].sum())
        count += int(both.sum())
        gt_total += int(gt_valid.sum())
    return bad / count, count / gt_total


def flow_rate(gt_dir, pred_dir) -> float:
    bad = count = 0
    for frame in FRAMES:
        gt, gt_valid = kitti_png.read_flow(gt_dir / "flow_occ" / f"{frame}_10.png")
        est, est_valid = kitti_png.read_flow(pred_dir / "flow" / f"{frame}_10.png")
        assert est_valid.all()  # both flow baselines are dense
        err = np.linalg.norm(gt - est, axis=2)
        bad += int(outliers(err, np.linalg.norm(gt, axis=2))[gt_valid].sum())
        count += int(gt_valid.sum())
    return bad / count


@pytest.fixture(scope="module")
def predictions(tmp_path_factory):
    """Run every baseline once on the real frames; returns {adapter: output folder}."""
    data = kitti_training()
    runs = {
        "opencv-stereo": [],
        "opencv-flow": [],
        "zero-flow": [],
        "constant-disparity": ["--set", f"fit_gt={data}"],
    }
    out = {}
    for name, extra in runs.items():
        folder = tmp_path_factory.mktemp("pred") / name
        assert predict(name, data, folder, *extra) == 0
        out[name] = folder
    return out


@pytest.mark.parametrize(
    ("adapter", "maps"),
    [
        ("opencv-stereo", ("disp_0", "disp_1", "flow")),
        ("opencv-flow", ("flow",)),
        ("zero-flow", ("flow",)),
        ("constant-disparity", ("disp_0", "disp_1")),
    ],
)
def test_baseline_writes_kitti_pngs_of_the_gt_size(predictions, adapter, maps):
    folder = predictions[adapter]
    present = sorted(p.name for p in folder.iterdir() if p.is_dir())
    assert present == sorted(maps)
    for name in maps:
        for frame in FRAMES:
            gt = cv2.imread(str(kitti_training() / "disp_occ_0" / f"{frame}_10.png"), cv2.IMREAD_UNCHANGED)
            image = cv2.imread(str(folder / name / f"{frame}_10.png"), cv2.IMREAD_UNCHANGED)
            assert image.dtype == np.uint16
            assert image.shape[:2] == gt.shape
            assert image.ndim == (3 if name == "flow" else 2)
    info = json.loads((folder / "prediction_info.json").read_text())
    assert info["adapter"]["adapter"] == adapter
    assert info["frames"] == list(FRAMES)


def test_sgbm_disparity_is_far_better_than_the_constant_floor(predictions):
    data = kitti_training()
    stereo_d1, stereo_density = disparity_rate(data, predictions["opencv-stereo"], "disp_occ_0", "disp_0")
    constant_d1, constant_density = disparity_rate(
        data, predictions["constant-disparity"], "disp_occ_0", "disp_0"
    )
    stereo_d2, _ = disparity_rate(data, predictions["opencv-stereo"], "disp_occ_1", "disp_1")
    assert constant_density == 1.0
    assert 0.5 < stereo_density < 1.0  # SGBM leaves holes (left border, occlusions); they stay invalid
    assert stereo_d1 < 0.5 and stereo_d2 < 0.5
    assert stereo_d1 < constant_d1 / 4


def test_zero_flow_outliers_are_exactly_the_gt_pixels_moving_more_than_3px(predictions):
    data = kitti_training()
    moving = total = 0
    for frame in FRAMES:
        gt, valid = kitti_png.read_flow(data / "flow_occ" / f"{frame}_10.png")
        magnitude = np.linalg.norm(gt, axis=2)
        moving += int((magnitude[valid] > 3).sum())  # err = |gt|, so the 5 % test always holds there
        total += int(valid.sum())
    zero_fl = flow_rate(data, predictions["zero-flow"])
    assert zero_fl == moving / total
    assert zero_fl > 0.05


def test_dis_flow_beats_zero_flow_and_stereo_uses_the_same_flow(predictions):
    data = kitti_training()
    dis_fl = flow_rate(data, predictions["opencv-flow"])
    assert dis_fl < flow_rate(data, predictions["zero-flow"]) / 2
    for frame in FRAMES:
        a = cv2.imread(str(predictions["opencv-flow"] / "flow" / f"{frame}_10.png"), cv2.IMREAD_UNCHANGED)
        b = cv2.imread(str(predictions["opencv-stereo"] / "flow" / f"{frame}_10.png"), cv2.IMREAD_UNCHANGED)
        assert np.array_equal(a, b)


def test_constant_disparity_is_the_pooled_gt_median_and_records_its_fit(predictions):
    data = kitti_training()
    pooled = np.concatenate(
        [
            disp[valid]
            for disp, valid in (kitti_png.read_disparity(data / "disp_occ_0" / f"{f}_10.png") for f in FRAMES)
        ]
    )
    median = float(np.median(pooled))
    info = json.loads((predictions["constant-disparity"] / "prediction_info.json").read_text())["adapter"]
    assert info["disparity_px"] == median
    assert info["fit"]["frames"] == list(FRAMES)
    assert info["fit"]["pixels"] == pooled.size
    assert len(info["fit"]["gt_sha256"]) == 64
    raw = kitti_png.read_disparity_raw(predictions["constant-disparity"] / "disp_1" / "000003_10.png")
    assert np.unique(raw).tolist() == [int(median * 256)]  # the writer truncates d * 256


def test_stereo_is_deterministic_and_states_its_sgbm_parameters(predictions, tmp_path):
    data = kitti_training()
    again = tmp_path / "again"
    assert predict("opencv-stereo", data, again, "--frames", "2") == 0
    for name in ("disp_0", "disp_1", "flow"):
        first = (predictions["opencv-stereo"] / name / "000002_10.png").read_bytes()
        assert (again / name / "000002_10.png").read_bytes() == first
    info = json.loads((again / "prediction_info.json").read_text())["adapter"]
    assert info["sgbm"]["numDisparities"] == 128  # auto rule at KITTI's width 1242
    assert info["sgbm"]["P1"] == 8 * 3 * 5**2 and info["sgbm"]["P2"] == 32 * 3 * 5**2
    assert info["flow"]["method"] == "cv2.DISOpticalFlow" and info["flow"]["preset"] == "medium"
    assert "stereo" in info["inputs"]


def test_stereo_npz_depth_is_fx_baseline_over_disparity(tmp_path):
    data = kitti_training()
    out = tmp_path / "npz"
    assert predict("opencv-stereo", data, out, "--format", "npz", "--frames", "2") == 0
    arrays = np.load(out / "000002_10.npz")
    fx = intrinsics(data / "calib_cam_to_cam" / "000002.txt")[0, 0]
    disp, depth = arrays["disp_0"], arrays["depth"]
    valid = np.isfinite(disp)
    assert np.isnan(depth[~valid]).all()
    np.testing.assert_allclose(depth[valid], fx * 0.54 / disp[valid], rtol=1e-6)


def test_sample_through_flow_on_a_hand_computed_grid():
    values = np.arange(12, dtype=np.float32).reshape(3, 4)  # values[y, x] = 4 y + x
    flow = np.zeros((3, 4, 2), dtype=np.float32)
    flow[..., 0] = 0.5  # half a pixel right: mean of the two horizontal neighbours
    flow[2, 0] = (0.0, -1.0)  # one row up
    flow[0, 1] = (-2.0, 0.0)  # leaves the image on the left
    out = sample_through_flow(values, flow)
    assert out[1, 1] == pytest.approx(5.5)
    assert out[2, 0] == pytest.approx(4.0)
    assert np.isnan(out[0, 1])
    assert np.isnan(out[:, 3]).all()  # x + 0.5 = 3.5 is beyond the last column
    values[1, 2] = np.nan
    assert np.isnan(sample_through_flow(values, flow)[1, 1])  # touches the invalid pixel


@pytest.mark.parametrize(("width", "expected"), [(1242, 128), (1224, 128), (621, 64), (414, 48), (64, 16)])
def test_auto_num_disparities_scales_128_with_width(width, expected):
    assert auto_num_disparities(width) == expected


def test_zero_flow_and_constant_disparity_follow_the_pair_size():
    image = np.zeros((7, 9, 3), dtype=np.uint8)
    pair = FramePair("x", image, image, intrinsics=np.diag([100.0, 100.0, 1.0]))
    flow = registry.create("zero-flow").predict(pair).flow
    assert flow.shape == (7, 9, 2) and not flow.any()
    prediction = registry.create("constant-disparity", value=20.0).predict(pair)
    assert prediction.disp_0.shape == (7, 9) and (prediction.disp_1 == 20.0).all()
    assert prediction.depth == pytest.approx(np.full((7, 9), 100.0 * 0.54 / 20.0))
    assert prediction.flow is None


@pytest.mark.parametrize(
    ("adapter", "options", "message"),
    [
        ("constant-disparity", [], "exactly one of"),
        ("constant-disparity", ["value=-2"], "positive number"),
        ("opencv-stereo", ["num_disparities=100"], "multiple of 16"),
        ("opencv-stereo", ["block_size=4"], "odd"),
        ("opencv-flow", ["flow=lucas"], "flow='lucas' unknown"),
        ("opencv-flow", ["dis_preset=slow"], "dis_preset='slow' unknown"),
    ],
)
def test_bad_options_exit_2_with_one_line(tmp_path, capsys, adapter, options, message):
    data = kitti_training()
    sets = [arg for option in options for arg in ("--set", option)]
    assert predict(adapter, data, tmp_path / "o", *sets) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_constant_disparity_fit_needs_a_gt_folder(tmp_path, capsys):
    data = kitti_training()
    out = tmp_path / "o"
    (tmp_path / "not-gt").mkdir()  # beside the output: an output inside an input is refused first
    assert predict("constant-disparity", data, out, "--set", f"fit_gt={tmp_path / 'not-gt'}") == 2
    assert "disp_occ_0: folder not found" in capsys.readouterr().err


def test_registry_lists_the_stereo_baseline_as_stereo():
    specs = registry.available()
    assert specs["opencv-stereo"].inputs == "stereo"
    assert "STEREO" in specs["opencv-stereo"].description
    assert {specs[n].task for n in ("opencv-flow", "zero-flow")} == {"flow"}


def score(gt_dir, pred_dir, out) -> dict:
    assert main(["score", str(gt_dir), str(pred_dir), "--out", str(out), "--quiet"]) == 0
    return json.loads((out / "metrics.json").read_text())["metrics"]


def test_monosf_score_agrees_with_the_tests_own_counts(predictions, tmp_path):
    data = kitti_training()
    metrics = score(data, predictions["opencv-stereo"], tmp_path / "stereo")
    for prefix, gt_name, pred_name in (("D1", "disp_occ_0", "disp_0"), ("D2", "disp_occ_1", "disp_1")):
        rate, density = disparity_rate(data, predictions["opencv-stereo"], gt_name, pred_name)
        assert metrics[f"{prefix}-all-est"] == pytest.approx(100 * rate, abs=1e-4)
        assert metrics[f"{prefix}-density"] == pytest.approx(100 * density, abs=1e-4)
        # Holes filled by the devkit interpolation are scored too: worse than the est subset, still < 50 %.
        assert metrics[f"{prefix}-all-est"] < metrics[f"{prefix}-all"] < 50
    assert metrics["Fl-all"] == pytest.approx(100 * flow_rate(data, predictions["opencv-stereo"]), abs=1e-4)
    # An SF outlier is an outlier of D1, D2 or Fl: at least the worst of the three, at most their sum.
    parts = [metrics[f"{p}-all"] for p in ("D1", "D2", "Fl")]
    assert max(parts) <= metrics["SF-all"] <= sum(parts)


def test_trivial_floors_scored_together_are_far_worse_than_stereo(predictions, tmp_path):
    data = kitti_training()
    trivial = tmp_path / "trivial"
    trivial.mkdir()
    for source, name in (
        ("constant-disparity", "disp_0"),
        ("constant-disparity", "disp_1"),
        ("zero-flow", "flow"),
    ):
        (trivial / name).symlink_to(predictions[source] / name, target_is_directory=True)
    floor = score(data, trivial, tmp_path / "floor")
    stereo = score(data, predictions["opencv-stereo"], tmp_path / "stereo")
    zero_only = score(data, predictions["zero-flow"], tmp_path / "zero")
    assert (
        floor["Fl-all"]
        == zero_only["Fl-all"]
        == pytest.approx(100 * flow_rate(data, predictions["zero-flow"]))
    )
    for metric in ("D1-all", "D2-all", "Fl-all", "SF-all"):
        assert stereo[metric] < floor[metric] / 2
    assert "SF-all" not in zero_only  # flow alone cannot be scored as scene flow


def test_stereo_without_right_images_is_a_one_line_error(tmp_path, capsys):
    data = tmp_path / "data"
    make_scene_flow_dataset(data, n_frames=1, height=40, width=120)
    for image in (data / "image_3").iterdir():
        image.unlink()
    assert predict("opencv-stereo", data, tmp_path / "o") == 2
    assert "image_3/000000_10.png: file not found" in capsys.readouterr().err
    # The monocular baselines never read image_3.
    assert predict("opencv-flow", data, tmp_path / "f") == 0


def test_parallel_scoring_after_opencv_ran_in_the_same_process(tmp_path):
    """A runner predicts with OpenCV, then scores with workers: forked workers used to deadlock there."""
    script = f"""
import sys
from monosf.bench.cli import main
from monosf.bench.data.synthetic_scene import make_scene_flow_dataset
data, pred = {str(tmp_path / "data")!r}, {str(tmp_path / "pred")!r}
make_scene_flow_dataset(data, n_frames=2, height=40, width=120)
assert main(["predict", "--adapter", "opencv-stereo", "--data", data, "--out", pred]) == 0
sys.exit(main(["score", data, pred, "--out", {str(tmp_path / "score")!r}, "--workers", "2", "--quiet"]))
"""
    # A deadlock would hang the suite; the subprocess turns it into a failure instead.
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / "score" / "metrics.json").read_text())["frames"] == ["000000", "000001"]
