"""Numbers as tables and figures print them."""

from __future__ import annotations

import numpy as np


def significant(value: float, digits: int = 3) -> str:
    """``value`` rounded to ``digits`` significant digits, never in exponent notation
    (1211.3 -> "1210", 0.0001234 -> "0.000123", 3.0 -> "3")."""
    return np.format_float_positional(value, precision=digits, unique=False, fractional=False, trim="-")
