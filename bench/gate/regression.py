"""The CI regression gate's core: compare the flat ``metrics`` of a result with a baseline's.

A metric regresses when it is worse than the baseline by more than its tolerance, direction-aware
(:func:`monosf.metrics.directions.worse_by`), in the metric's own unit: percentage points for the KITTI
outlier rates. A metric the baseline has but the result lacks (or has as null) regresses too, unless
missing metrics are allowed; metrics only the result has, or whose direction is unknown, are listed
but not judged.

Result documents are read (and their figures checked) by :mod:`monosf.metrics.io.result_files`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from monosf.metrics.directions import direction, worse_by
from monosf.metrics.errors import InputError

# The readers live with the other result readers; re-exported for the gate's callers (check, the plugin).
from monosf.metrics.io.result_files import check_figures as check_figures
from monosf.metrics.io.result_files import load_metrics as load_metrics

# Figures are written rounded to 1e-6; this absorbs only the float noise of the subtraction.
_SLACK = 1e-9

OK, IMPROVED, REGRESSED, MISSING, NOT_JUDGED = "ok", "improved", "REGRESSED", "MISSING", "not judged"


@dataclass(frozen=True)
class MetricComparison:
    metric: str
    baseline: float | None
    result: float | None
    tolerance: float
    status: str
    worse_by: float | None  # in the metric's unit; negative = better

    @property
    def failed(self) -> bool:
        return self.status in (REGRESSED, MISSING)


@dataclass(frozen=True)
class RegressionReport:
    comparisons: tuple[MetricComparison, ...]

    @property
    def passed(self) -> bool:
        return not any(c.failed for c in self.comparisons)

    @property
    def judged(self) -> int:
        return sum(c.status in (OK, IMPROVED, REGRESSED) for c in self.comparisons)

    @property
    def failures(self) -> list[MetricComparison]:
        return [c for c in self.comparisons if c.failed]


def compare_metrics(
    result: Mapping[str, float | None],
    baseline: Mapping[str, float | None],
    tolerances: Mapping[str, float] | None = None,
    default_tolerance: float = 0.0,
    allow_missing: bool = False,
) -> RegressionReport:
    """Judge every metric of ``baseline`` (then those only in ``result``) against its tolerance.

    ``tolerances`` maps metric name -> allowed worsening (>= 0, metric units); each name must be a metric of
    the baseline or the result, so that a typo cannot silently disable the gate.
    """
    check_figures(result, "result")
    check_figures(baseline, "baseline")
    tolerances = dict(tolerances or {})
    for name, tolerance in tolerances.items():
        if name not in baseline and name not in result:
            raise InputError(f"--tolerance {name}: no such metric in the result or the baseline")
        if not math.isfinite(tolerance) or tolerance < 0:
            raise InputError(f"--tolerance {name}={tolerance}: must be a finite number >= 0")
    if not math.isfinite(default_tolerance) or default_tolerance < 0:
        raise InputError(f"default tolerance {default_tolerance}: must be a finite number >= 0")
    comparisons = []
    for name in list(baseline) + [n for n in result if n not in baseline]:
        tolerance = tolerances.get(name, default_tolerance)
        old, new = baseline.get(name), result.get(name)
        if old is None or direction(name) is None:
            status, worse = NOT_JUDGED, None
        elif new is None:
            status, worse = (NOT_JUDGED if allow_missing else MISSING), None
        else:
            worse = worse_by(name, float(old), float(new))
            if worse > tolerance + _SLACK:
                status = REGRESSED
            elif worse < -_SLACK:
                status = IMPROVED
            else:
                status = OK
        comparisons.append(MetricComparison(name, old, new, tolerance, status, worse))
    return RegressionReport(tuple(comparisons))


def _fmt(value: float | None, signed: bool = False) -> str:
    if value is None:
        return "n/a"
    if math.isinf(value):
        return "inf"
    return f"{value:+.4f}" if signed else f"{value:.4f}"


def diff_table(report: RegressionReport) -> str:
    """A fixed-width table: metric, baseline, result, worse-by, tolerance, status (failures first)."""
    ordered = sorted(report.comparisons, key=lambda c: not c.failed)
    header = ("metric", "baseline", "result", "worse by", "tolerance", "status")
    rows = [
        (
            c.metric,
            _fmt(c.baseline),
            _fmt(c.result),
            _fmt(c.worse_by, signed=True),
            _fmt(c.tolerance),
            c.status,
        )
        for c in ordered
    ]
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = [
        "  ".join(
            cell.ljust(w) if i in (0, 5) else cell.rjust(w)
            for i, (cell, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()
        for row in [header, *rows]
    ]
    return "\n".join(lines) + "\n"
