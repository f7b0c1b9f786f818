"""The CI regression gate's core: compare the flat ``metrics`` of a result with a baseline's.

A metric regresses when it is worse than the baseline by more than its tolerance, direction-aware
(:func:`monosf.metrics.directions.worse_by`), in the metric's own unit: percentage points for the KITTI
outlier rates. A metric the baseline has but the result lacks (or has as null) regresses too, unless
missing metrics are allowed; metrics only the result has, or whose direction is unknown, are listed
but not judged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from monosf.metrics.directions import direction, worse_by
from monosf.metrics.errors import InputError
from monosf.metrics.io.json_input import read_json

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


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_figures(metrics: Mapping, source: str) -> None:
    """Raise InputError unless every figure is a finite number or null.

    A NaN or infinity cannot be compared (NaN is neither better nor worse; JSON has no such numbers, but
    Python's reader accepts ``NaN``/``Infinity`` literals and overflows like ``1e999``): it is unreadable
    input, never a pass. ``source`` names the file (or argument) in the message.
    """
    for name, value in metrics.items():
        if value is None:
            continue
        if not _is_number(value):
            raise InputError(
                f"{source}: metric {name!r} is {type(value).__name__}, expected a number or null"
            )
        try:
            finite = math.isfinite(float(value))
        except OverflowError:  # an integer beyond float range
            finite = False
        if not finite:
            shown = value if isinstance(value, float) else f"an integer of {len(str(abs(value)))} digits"
            raise InputError(f"{source}: metric {name!r} is {shown}, expected a finite number or null")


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


def load_metrics(path: str | Path) -> dict:
    """A result document (``metrics.json`` or the folder holding it), checked to have a flat ``metrics``
    dict of name -> number or null."""
    path = Path(path)
    if path.is_dir():
        path = path / "metrics.json"
    document = read_json(path)
    if not isinstance(document, dict) or not isinstance(document.get("metrics"), dict):
        raise InputError(f"{path}: no 'metrics' object (expected a monosf-bench result JSON)")
    check_figures(document["metrics"], str(path))
    return document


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
