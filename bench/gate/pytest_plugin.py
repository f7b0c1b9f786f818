"""pytest plugin (entry point ``pytest11: monosf``): the ``monosf_check`` fixture, the same gate as
``monosf check`` for projects that test their model with pytest::

    def test_no_regression(monosf_check, tmp_path):
        ...  # produce tmp_path / "metrics.json" with `monosf score`
        monosf_check(tmp_path / "metrics.json", "tests/baseline.json", {"D1-all": 0.5})

The call fails the test with the diff table when a metric is worse than tolerated and returns the
:class:`monosf.bench.gate.regression.RegressionReport` otherwise. This module imports nothing but pytest at load
time, so installing the suite cannot slow down or break another project's pytest start-up.
"""

from __future__ import annotations

import pytest


def _metrics_of(source, what: str) -> dict:
    """A flat metrics dict from a path (result JSON or folder), a result document or a metrics dict."""
    from monosf.bench.gate.regression import check_figures, load_metrics

    if isinstance(source, dict):
        inner = source.get("metrics", source)
        if not isinstance(inner, dict):
            raise TypeError(f"monosf_check: {what} has a non-dict 'metrics'")
        check_figures(inner, f"monosf_check {what}")
        return inner
    return load_metrics(source)["metrics"]


@pytest.fixture
def monosf_check():
    """``check(result, baseline, tolerances=None, default_tolerance=0.0, allow_missing=False)``."""

    def check(result, baseline, tolerances=None, default_tolerance: float = 0.0, allow_missing: bool = False):
        from monosf.bench.gate.regression import compare_metrics, diff_table

        report = compare_metrics(
            _metrics_of(result, "result"),
            _metrics_of(baseline, "baseline"),
            tolerances or {},
            default_tolerance=default_tolerance,
            allow_missing=allow_missing,
        )
        if report.judged == 0:
            pytest.fail("monosf_check: no metric could be judged (none in common with a known direction)")
        if not report.passed:
            names = ", ".join(c.metric for c in report.failures)
            pytest.fail(f"monosf_check: worse than tolerated: {names}\n{diff_table(report)}", pytrace=False)
        return report

    return check
