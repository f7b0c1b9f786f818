"""``monosf run`` on ``kitti-eigen-test`` rows: KITTI raw layout, split file, GT depth found or generated.

The raw frames are real (``raw_tiny``: 2011_09_26_drive_0023_sync frames 0-6; KITTI 2015 training frame 000002
is raw 2011_09_26_drive_0005_sync frame 10, its ``_11`` image frame 11). ``raw_tiny`` has no velodyne scans, so
its GT file is built from TRI's projected velodyne depth (``proj_depth/velodyne/image_02``, camera-z depth in
metres); the on-the-fly generation is tested on frame 000002's real scan laid out as a raw drive.
"""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest
from monosf.adapters.io.kitti_frames import load_raw_pair, raw_pair_files
from monosf.bench.cli import main
from monosf.metrics.io.gt_depths_file import load_gt_depths, save_gt_depths
from monosf.metrics.io.kitti_raw import RawFrame, read_proj_depth

from tests.conftest import shared_path

DRIVE = "2011_09_26_drive_0023_sync"
FX_2011_09_26 = 721.5377  # P_rect_02[0, 0] of 2011_09_26/calib_cam_to_cam.txt


def _split_line(frame: RawFrame) -> str:
    return f"{frame.date}/{frame.drive} {frame.frame:010d} {frame.side}\n"


def test_raw_pairs_use_the_next_frame_else_the_previous_and_the_date_calibration():
    raw = shared_path("kitti", "raw_tiny")
    middle = raw_pair_files(raw, RawFrame("2011_09_26", DRIVE, 2))
    assert middle["image_t1"].name == "0000000003.png"
    last = raw_pair_files(raw, RawFrame("2011_09_26", DRIVE, 6))  # the drive copy ends at frame 6
    assert last["image_t1"].name == "0000000005.png"
    assert last["right_t1"] == raw / "2011_09_26" / DRIVE / "image_03" / "data" / "0000000005.png"
    pair = load_raw_pair(raw, RawFrame("2011_09_26", DRIVE, 2), right=True)
    assert pair.frame_id == f"{DRIVE}_0000000002"
    assert pair.size == (375, 1242) and pair.right_t1 is not None
    assert pair.intrinsics[0, 0] == pytest.approx(FX_2011_09_26)
    assert pair.intrinsics[:2, 2] == pytest.approx([609.5593, 172.854])


@pytest.fixture
def eigen_root(tmp_path):
    """A --data-root laid out as a researcher would: kitti_raw/ and splits/ with the GT beside the split."""
    raw = shared_path("kitti", "raw_tiny")
    root = tmp_path / "data"
    (root / "splits").mkdir(parents=True)
    (root / "kitti_raw").symlink_to(raw)
    frames = [RawFrame("2011_09_26", DRIVE, 2), RawFrame("2011_09_26", DRIVE, 6)]
    (root / "splits" / "eigen_test_files.txt").write_text("".join(map(_split_line, frames)))
    maps = [read_proj_depth(f.proj_depth_path(raw)) for f in frames]
    save_gt_depths(root / "splits" / "gt_depths.npz", maps, [f.frame_id for f in frames], "camera-z")
    checkpoint = tmp_path / "checkpoints" / "full_model_eigen" / "checkpoint_eigen_split.ckpt"
    checkpoint.parent.mkdir(parents=True)
    shutil.copyfile(shared_path("reference", "selfmonosf", "selfmonosf_random_seed0.ckpt"), checkpoint)
    return root, [f.frame_id for f in frames], tmp_path


def test_table6_eigen_row_runs_from_the_raw_layout_is_cached_and_says_why_without_gt(eigen_root, capsys):
    pytest.importorskip("torch")
    root, frame_ids, tmp = eigen_root
    results = tmp / "results"
    args = ["run", "table6", "--data-root", str(root), "--results", str(results)]
    args += ["--checkpoint-dir", str(tmp / "checkpoints")]

    assert main(args) == 0
    out = capsys.readouterr().out
    assert re.search(r"eigen-self-mono-sf/depth +done", out)
    result_dir = results / "table6" / "eigen-self-mono-sf" / "depth"
    document = json.loads((result_dir / "metrics.json").read_text())
    assert document["frames"] == frame_ids
    assert document["protocol"]["name"] == "eigen-selfmonosf"
    assert set(document["metrics"]) == {"abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3", "runtime"}
    assert document["metrics"]["runtime"] > 0
    assert document["provenance"]["dataset"]["gt_depths"] == str(root / "splits" / "gt_depths.npz")

    # The row's figures are those of scoring the cached predictions by hand with the same GT and split.
    cache = results / ".cache" / "predictions" / document["provenance"]["prediction_cache_key"]
    direct = tmp / "direct"
    score = [
        "score-depth",
        str(root / "splits" / "gt_depths.npz"),
        str(cache),
        "--protocol",
        "eigen-selfmonosf",
        "--pred-format",
        "npz",
    ]
    assert main([*score, "--split", str(root / "splits" / "eigen_test_files.txt"), "--out", str(direct)]) == 0
    by_hand = json.loads((direct / "metrics.json").read_text())["metrics"]
    assert {k: v for k, v in document["metrics"].items() if k != "runtime"} == by_hand
    capsys.readouterr()

    assert main(args) == 0
    assert re.search(r"eigen-self-mono-sf/depth +cached", capsys.readouterr().out)

    # --frames counts split lines: line 1 alone is scored from the cached prediction (GT and split cut to
    # it) and gives that frame's row of the full run's per_frame.csv.
    per_frame = (result_dir / "per_frame.csv").read_text().splitlines()
    header, second = per_frame[0].split(","), per_frame[2].split(",")
    assert main([*args, "--frames", "1"]) == 0
    assert re.search(r"eigen-self-mono-sf/depth +done", capsys.readouterr().out)
    single = json.loads((result_dir / "metrics.json").read_text())
    assert single["frames"] == [frame_ids[1]] == [second[0]]
    assert single["metrics"]["abs_rel"] == float(second[header.index("abs_rel")])
    assert single["metrics"]["a1"] == float(second[header.index("a1")])

    # A GT file of the wrong depth axis is refused, and with no GT at all (and no scans) the row says why.
    gt = root / "splits" / "gt_depths.npz"
    lidar = load_gt_depths(gt)
    save_gt_depths(gt, lidar.maps, lidar.frames, "lidar-x")
    assert main(args) == 0
    out = capsys.readouterr().out
    assert re.search(
        r"eigen-self-mono-sf/depth +skipped .*depth axis lidar-x, the protocol needs camera-z", out
    )
    gt.unlink()
    assert main(args) == 0
    line = next(s for s in capsys.readouterr().out.splitlines() if s.startswith("eigen-self-mono-sf/depth"))
    assert "skipped" in line and "no gt_depths.npz in" in line
    assert "no velodyne scan to make one for 2 of 2 split frames" in line
    assert f"{DRIVE}/velodyne_points/data/0000000002.bin" in line


CONSTANT_ROW = """
id = "eigen_constant"
title = "Eigen rows with a constant disparity"
paper_label = "table:eigen-constant"

[[columns]]
metric = "abs_rel"
header = "Abs Rel"

[[rows]]
id = "constant"
label = "Constant disparity 20 px"
data = "kitti-eigen-test"
[rows.runs.depth]
adapter = "constant-disparity"
protocol = "eigen-selfmonosf"
options = { value = 20.0 }
"""


def test_missing_split_file_is_a_reason_not_a_crash(tmp_path, capsys):
    raw = shared_path("kitti", "raw_tiny")
    experiment = tmp_path / "eigen_constant.toml"
    experiment.write_text(CONSTANT_ROW)
    args = [
        "run",
        str(experiment),
        "--data",
        f"kitti-eigen-test={raw}",
        "--results",
        str(tmp_path / "results"),
    ]
    assert main(args) == 0
    line = next(s for s in capsys.readouterr().out.splitlines() if s.startswith("constant/depth"))
    assert "skipped" in line and "no Eigen split file: give --split FILE" in line
    assert f"under {raw.resolve()}" in line  # --data is resolved (raw may be reached through a symlink)


def test_gt_is_generated_from_the_velodyne_scans_into_the_cache_once(tmp_path, capsys):
    training = shared_path("kitti", "scene_flow_2015", "training")
    drive = tmp_path / "raw" / "2011_09_26" / "2011_09_26_drive_0005_sync"
    for camera, folder in (("image_02", "image_2"), ("image_03", "image_3")):
        (drive / camera / "data").mkdir(parents=True)
        for suffix, number in (("10", 10), ("11", 11)):
            shutil.copyfile(
                training / folder / f"000002_{suffix}.png", drive / camera / "data" / f"{number:010d}.png"
            )
    (drive / "velodyne_points" / "data").mkdir(parents=True)
    shutil.copyfile(
        training / "velodyne_points" / "000002.bin", drive / "velodyne_points" / "data" / "0000000010.bin"
    )
    for name in ("calib_cam_to_cam", "calib_velo_to_cam"):
        shutil.copyfile(training / name / "000002.txt", tmp_path / "raw" / "2011_09_26" / f"{name}.txt")
    split = tmp_path / "split.txt"
    split.write_text("2011_09_26/2011_09_26_drive_0005_sync 0000000010 l\n")
    experiment = tmp_path / "eigen_constant.toml"
    experiment.write_text(CONSTANT_ROW)
    results = tmp_path / "results"
    args = ["run", str(experiment), "--data", f"kitti-eigen-test={tmp_path / 'raw'}", "--split", str(split)]
    args += ["--results", str(results)]

    assert main(args) == 0
    assert re.search(r"constant/depth +done", capsys.readouterr().out)
    generated = list((results / ".cache" / "gt_depths").glob("*/gt_depths.npz"))
    assert len(generated) == 1
    gt = load_gt_depths(generated[0])
    assert gt.depth_axis == "camera-z" and gt.frames == ["2011_09_26_drive_0005_sync_0000000010"]
    # It is what `monosf gt-depth` writes for the split.
    direct = tmp_path / "direct.npz"
    assert (
        main(
            [
                "gt-depth",
                str(tmp_path / "raw"),
                "--split",
                str(split),
                "--out",
                str(direct),
                "--depth-axis",
                "camera-z",
            ]
        )
        == 0
    )
    np.testing.assert_array_equal(gt.maps[0], load_gt_depths(direct).maps[0])

    # Constant disparity 20 px is depth fx * 0.54 / 20 = 19.48 m everywhere; no crop, no scaling.
    depth = gt.maps[0].astype(np.float64)
    values = depth[(depth > 1e-3) & (depth < 80)]
    pred = FX_2011_09_26 * 0.54 / 20.0
    document = json.loads((results / "eigen_constant" / "constant" / "depth" / "metrics.json").read_text())
    # (the adapter stores that depth as float32, hence rel=1e-6)
    assert document["metrics"]["abs_rel"] == pytest.approx(np.mean(np.abs(values - pred) / values), rel=1e-6)
    assert document["metrics"]["a1"] == pytest.approx(
        np.mean(np.maximum(values / pred, pred / values) < 1.25)
    )
    assert document["provenance"]["dataset"]["gt_generated_from_velodyne"] is True

    stamp = generated[0].stat().st_mtime_ns
    assert main(args) == 0
    assert re.search(r"constant/depth +cached", capsys.readouterr().out)
    assert generated[0].stat().st_mtime_ns == stamp
