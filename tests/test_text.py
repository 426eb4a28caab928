"""The recorder's compiled text rendering gives the bytes of its printf template."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bipedrl.recording.text import NSEC, NUMBER, SEC, WORD, RowFormat, Slot


def _numbers(prec: int, n: int, nan_text: str = "") -> tuple[RowFormat, np.ndarray]:
    fmt = ",".join([f"%.{prec}g"] * n) + "\n"
    return RowFormat(fmt, [Slot(NUMBER, i) for i in range(n)], nan_text=nan_text), n


def _same(rf: RowFormat, batch: np.ndarray) -> None:
    text, at = rf.render(batch)
    rows = batch.tolist()
    assert at[0] == 0 and at[-1] == len(text)
    for r, row in enumerate(rows):
        assert text[at[r]:at[r + 1]] == rf.python(row), row


@pytest.mark.parametrize("prec", [1, 3, 6, 7, 8, 9])
def test_numbers_of_every_exponent_as_python_writes_them(prec):
    rng = np.random.default_rng(prec)
    rf, n = _numbers(prec, 12)
    m = rng.standard_normal((20000, n)) * 10.0 ** rng.integers(-40, 40, (20000, n))
    m[::3, 0] = np.round(m[::3, 0], 3)  # short decimals: trailing zeros to drop
    m[::5, 1] = rng.integers(-10**6, 10**6, len(m[::5]))  # integers
    m[::7, 2] = 10.0 ** rng.integers(-30, 30, len(m[::7]))  # powers of ten
    m[::11, 3] = np.nextafter(10.0 ** rng.integers(-10, 10, len(m[::11])), 0)  # just below
    m[::13, 4] = rng.integers(0, 10**prec, len(m[::13])) + 0.5  # ties: the fallback
    _same(rf, m)


def test_special_values():
    rf, n = _numbers(9, 1, nan_text="null")
    vals = [0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, -5e-324, 2.2250738585072014e-308,
            1.7976931348623157e308, 1e-5, 1e-4, 0.0001234, 99999999.5, 999999999.5,
            123456789.0, 1234567890.0, 0.5, 2.5, 1.0000000005, 1e16, 1e22, 1e23, -1e-300]
    _same(rf, np.array(vals).reshape(-1, 1))
    text, _ = rf.render(np.array([[math.nan]]))
    assert text == b"null\n"


@settings(max_examples=3000, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=8),
       st.integers(1, 9))
def test_any_double(xs, prec):
    rf, _ = _numbers(prec, len(xs))
    _same(rf, np.array([xs]))


def test_times_words_and_literals():
    rf = RowFormat('{"t":{"sec":%d,"nsec":%d},"phase":"%s","x":[%.7g,%.7g]}',
                   [Slot(SEC, 0), Slot(NSEC, 0), Slot(WORD, 1, ("stand", "ssp", "dsp")),
                    Slot(NUMBER, 2), Slot(NUMBER, 3)], nan_text="null")
    t = np.array([0.0, 0.001, 0.999, 1.0, 12.345, 1e4 + 0.0005, -0.25, 3.0000000004])
    m = np.column_stack([t, np.arange(len(t)) % 3, np.sin(t), np.where(t > 1, math.nan, t)])
    _same(rf, m)
    text, _ = rf.render(m[:1])
    assert text == b'{"t":{"sec":0,"nsec":0},"phase":"stand","x":[0,0]}'
    text, _ = rf.render(m[4:5])
    assert text == b'{"t":{"sec":12,"nsec":345000000},"phase":"ssp","x":[-0.219567,null]}'


def test_empty_batch():
    rf, n = _numbers(9, 3)
    text, at = rf.render(np.zeros((0, n)))
    assert text == b"" and at.tolist() == [0]


@pytest.mark.parametrize("fmt, slots, match", [
    ("%.9g,%.9g", [Slot(NUMBER, 0)], "slots"),
    ("%f", [], "takes"),
    ("100%% %.9g", [Slot(NUMBER, 0)], "takes"),
    ("%.12g", [Slot(NUMBER, 0)], "precision"),
    ("%d", [Slot(NUMBER, 0)], "kind"),
    ("%s", [Slot(SEC, 0)], "kind"),
])
def test_bad_formats_are_refused(fmt, slots, match):
    with pytest.raises(ValueError, match=match):
        RowFormat(fmt, slots)


def test_a_column_outside_the_row_is_refused():
    rf = RowFormat("%.9g", [Slot(NUMBER, 5)])
    with pytest.raises(ValueError, match="column"):
        rf.render(np.zeros((2, 3)))


def test_a_code_without_a_word_is_refused():
    rf = RowFormat("%s", [Slot(WORD, 0, ("a", "b"))])
    with pytest.raises(ValueError, match="words"):
        rf.render(np.array([[2.0]]))


def test_a_time_that_is_not_finite_is_refused():
    rf = RowFormat("%d.%d", [Slot(SEC, 0), Slot(NSEC, 0)])
    with pytest.raises(ValueError, match="time"):
        rf.render(np.array([[math.nan]]))
