"""Numbers read back from a CSV compared at the precision they were written at.

metrics.csv is written with ``%.9g`` (9 significant digits); summary.csv, steps.csv and
learning.csv by pandas at full precision. A value recomputed from metrics.csv's rows and the
same value in summary.csv agree to the 9th significant digit, not to the last bit: where the
full value lies near a rounding boundary, a last-bit difference between machines moves the
written 9th digit by one. :func:`at_digits` compares to one unit in that digit.
"""

from __future__ import annotations

import math

import pytest

METRICS_DIGITS = 9
"""Significant digits of metrics.csv (``recording/text.py``: ``%.9g``)."""


def at_digits(x: float, digits: int = METRICS_DIGITS):
    """``pytest.approx(x)`` to one unit in the ``digits``-th significant digit of ``x``."""
    x = float(x)
    if x == 0.0 or not math.isfinite(x):
        return pytest.approx(x, abs=0.0)
    unit = 10.0 ** (math.floor(math.log10(abs(x))) - (digits - 1))
    return pytest.approx(x, rel=0.0, abs=unit)
