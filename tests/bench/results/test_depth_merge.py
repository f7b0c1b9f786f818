"""Merging score-depth shards gives the single run's figures exactly (means over images of exact values)."""

from __future__ import annotations

import json

import numpy as np
from monosf.bench.cli import main


def _write_set(root, ids, rng_seed):
    rng = np.random.default_rng(rng_seed)
    for frame_id in ids:
        gt = np.where(rng.random((30, 90)) < 0.3, rng.uniform(2, 70, (30, 90)), 0).astype(np.float32)
        pred = (gt * rng.uniform(0.8, 1.2, gt.shape) + (gt == 0) * 10).astype(np.float32)
        (root / "gt").mkdir(parents=True, exist_ok=True)
        (root / "pred").mkdir(parents=True, exist_ok=True)
        np.save(root / "gt" / f"{frame_id}.npy", gt)
        np.save(root / "pred" / f"{frame_id}.npy", pred)


def test_shards_merge_to_the_single_run_exactly(tmp_path):
    ids = [f"{i:06d}" for i in range(5)]
    _write_set(tmp_path / "all", ids, 1)
    for name, part in (("a", ids[:2]), ("b", ids[2:])):
        for kind in ("gt", "pred"):
            (tmp_path / name / kind).mkdir(parents=True)
            for frame_id in part:
                (tmp_path / name / kind / f"{frame_id}.npy").write_bytes(
                    (tmp_path / "all" / kind / f"{frame_id}.npy").read_bytes()
                )
    for name in ("all", "a", "b"):
        root = tmp_path / name
        args = ["score-depth", str(root / "gt"), str(root / "pred"), "--protocol", "eigen", "--crop", "none"]
        assert main([*args, "--median-scaling", "--out", str(tmp_path / f"score_{name}")]) == 0
    assert (
        main(["merge", str(tmp_path / "score_a"), str(tmp_path / "score_b"), "--out", str(tmp_path / "m")])
        == 0
    )
    single = json.loads((tmp_path / "score_all" / "metrics.json").read_text())
    merged = json.loads((tmp_path / "m" / "metrics.json").read_text())
    assert merged["metrics"] == single["metrics"]  # bit for bit
    assert merged["frames"] == single["frames"] and merged["pixels"] == single["pixels"]
    assert merged["scale_ratios"] == single["scale_ratios"]
    assert (tmp_path / "m" / "per_frame.csv").read_text() == (
        tmp_path / "score_all" / "per_frame.csv"
    ).read_text()


def test_overlapping_depth_shards_are_refused(tmp_path, capsys):
    ids = ["000000", "000001"]
    _write_set(tmp_path / "s", ids, 2)
    root = tmp_path / "s"
    args = ["score-depth", str(root / "gt"), str(root / "pred"), "--protocol", "eigen", "--crop", "none"]
    assert main([*args, "--out", str(tmp_path / "x")]) == 0
    assert main(["merge", str(tmp_path / "x"), str(tmp_path / "x"), "--out", str(tmp_path / "m")]) == 2
    assert "more than one result" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()
