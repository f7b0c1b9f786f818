"""Every file the official devkit wrote for the reference cases, reproduced byte for byte."""

from __future__ import annotations

import pytest
from monosf.bench.cli import main

from tests.conftest import SHARED, shared_path

CASES_ROOT = SHARED / "reference" / "devkit"
CASES = (
    sorted(p.name for p in CASES_ROOT.iterdir() if (p / "expected").is_dir()) if CASES_ROOT.is_dir() else []
)


@pytest.fixture(scope="module", params=CASES or [None])
def scored_case(request, tmp_path_factory):
    if request.param is None:
        pytest.skip(f"reference data not available: {CASES_ROOT}")
    case = CASES_ROOT / request.param
    out = tmp_path_factory.mktemp(request.param) / "out"
    assert main(["score", str(case / "gt"), str(case / "pred"), "--out", str(out), "--quiet"]) == 0
    return case, out


def test_every_expected_file_is_byte_identical(scored_case):
    case, out = scored_case
    expected_files = sorted(p for p in (case / "expected").rglob("*") if p.is_file())
    assert expected_files, "the reference case has no expected files"
    for expected in expected_files:
        produced = out / "devkit" / expected.relative_to(case / "expected")
        assert produced.read_bytes() == expected.read_bytes(), produced


def test_per_frame_files_for_every_frame_and_benchmark(scored_case):
    case, out = scored_case
    frames = sorted(p.name for p in (case / "gt" / "disp_occ_0").iterdir())
    stats = sorted(p.name for p in (out / "devkit").glob("stats_*.txt"))
    assert len(stats) == 8
    for stat in stats:
        errors_dir = out / "devkit" / stat.replace("stats_", "errors_").replace(".txt", "")
        assert sorted(p.name.replace(".txt", ".png") for p in errors_dir.iterdir()) == frames


def test_float32_vs_double_tie_rule_is_what_makes_it_exact(tmp_path, monkeypatch):
    """Comparing the ratio in float32 (ties = inliers) must break exactness on the tie case."""
    case = shared_path("reference", "devkit", "synthetic_edge_cases")
    from monosf.metrics.kitti import outliers, scene_flow

    original = outliers.disparity_outliers
    monkeypatch.setattr(scene_flow, "disparity_outliers", lambda g, e: original(g, e, tie_is_outlier=False))
    out = tmp_path / "float32_ties"
    assert main(["score", str(case / "gt"), str(case / "pred"), "--out", str(out), "--quiet"]) == 0
    expected = (case / "expected" / "stats_disp_occ_0.txt").read_bytes()
    assert (out / "devkit" / "stats_disp_occ_0.txt").read_bytes() != expected
