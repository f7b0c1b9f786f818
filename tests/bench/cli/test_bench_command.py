"""``monosf bench`` end to end on a real adapter (no timing assertions).

The command pins threads and CPU affinity for its whole process, so it runs in a subprocess here.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def monosf(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "monosf.bench.cli", *argv], capture_output=True, text=True, timeout=300
    )


def test_bench_times_predict_of_an_adapter_without_torch_model(shared, tmp_path):
    data = shared("kitti", "scene_flow_2015", "training")
    predictions = shared("kitti", "predictions", "unknown_dense_stereo")
    out = tmp_path / "runtime.json"
    argv = ["bench", "folder", "--set", f"path={predictions}", "--data", str(data), "--frame", "000003"]
    done = monosf(*argv, "--threads", "1", "--runs", "10", "--warmup", "1", "--json", str(out))
    assert done.returncode == 0, done.stderr
    report = json.loads(out.read_text())
    assert report["schema"] == "monosf-bench/runtime/1"
    assert report["protocol"]["pair"] == {"frame_id": "000003", "data": str(data), "size": [375, 1242]}
    assert report["conv_floor_s"] is None  # no adapter with a torch forward: no floor
    assert report["matmul_bound_s"] is None and report["matmul_bound_over_floor"] is None
    (result,) = report["results"]
    assert result["mode"] == "predict"
    assert result["runs"] == 10 and len(result["samples_s"]) == 10
    assert result["forward_q1_s"] <= result["forward_median_s"] <= result["forward_q3_s"]
    assert result["forward_iqr_s"] == result["forward_q3_s"] - result["forward_q1_s"]
    assert result["forward_over_floor"] is None
    assert result["peak_rss_bytes"] > 0
    assert report["forward_median_s"] == result["forward_median_s"]
    assert report["threads"]["torch_num_threads"] == 1
    assert "cpu_flags" in report["provenance"] and "torch" in report["provenance"]


def test_bench_refuses_fewer_than_ten_runs():
    done = monosf("bench", "folder", "--runs", "5")
    assert done.returncode == 2
    assert "--runs 5" in done.stderr


def test_bench_rejects_unknown_frame(shared):
    data = shared("kitti", "scene_flow_2015", "training")
    predictions = shared("kitti", "predictions", "unknown_dense_stereo")
    argv = ["bench", "folder", "--set", f"path={predictions}", "--data", str(data), "--frame", "999999"]
    done = monosf(*argv)
    assert done.returncode == 2
    assert "999999" in done.stderr


@pytest.mark.slow
def test_bench_selfmonosf_reports_forward_stages_and_floor_ratio(shared, tmp_path):
    checkpoint = shared("reference", "selfmonosf", "selfmonosf_random_seed0.ckpt")
    out = tmp_path / "selfmonosf.json"
    argv = ["bench", "selfmonosf", "--checkpoint", str(checkpoint), "--threads", "2", "--precision", "bf16"]
    argv += ["--runs", "10", "--warmup", "1", "--stage-runs", "1", "--paired-rounds", "2", "--json", str(out)]
    done = monosf(*argv)
    assert done.returncode == 0, done.stderr
    report = json.loads(out.read_text())
    (result,) = report["results"]
    assert result["mode"] == "forward"
    assert report["conv_floor"]["gflop"] == pytest.approx(152.408236032)
    assert len(report["conv_floor"]["convolutions"]) == 59
    assert report["conv_floor_s"] == pytest.approx(
        0.5 * (report["conv_floor_before_s"] + report["conv_floor_after_s"])
    )
    assert result["forward_over_floor"] == pytest.approx(result["forward_median_s"] / report["conv_floor_s"])
    assert report["matmul_bound_over_floor"] == pytest.approx(
        report["matmul_bound_s"] / report["conv_floor_s"]
    )
    assert "fp32 torch.mm" in report["protocol"]["matmul_bound"]
    # predict's cheaper forward is timed beside the full one, which stays the headline
    assert len(result["evaluation_samples_s"]) == 10
    assert result["evaluation_forward_over_floor"] == pytest.approx(
        result["evaluation_forward_median_s"] / report["conv_floor_s"]
    )
    assert report["forward_median_s"] == result["forward_median_s"]
    assert len(result["paired"]["ratios"]) == 2
    stages = result["stages_s"]
    assert set(stages) == {
        "pyramid",
        "correlation",
        "decoders",
        "warping",
        "post-processing",
        "other",
        "total",
    }
    assert sum(v for k, v in stages.items() if k != "total") == pytest.approx(stages["total"])
    described = result["adapter"]
    assert described["options"]["precision"] == "bf16"
    assert described["precision_used"] in ("bf16", "fp32")  # fp32 where the CPU lacks bf16
    assert described["options"]["forward_impl"] == "fast"
    assert described["predict_forward"].startswith("evaluation-only")
