"""Compiled text rendering of metric rows: the recorder's CSV lines and JSON messages.

The recorder writes every control step as one CSV line of 167 numbers (``%.9g``) and
seven JSON messages (``%.7g``). In Python each number costs one call of CPython's
correctly rounded ``float.__format__``, about 0.17 µs, so the text alone took ≈ 60 µs
of the recorder's ≈ 140 µs a row, as much as a third of a control step on the core the
recorder shares with a second job of a sweep (issue 13). :class:`RowFormat` renders a
whole batch in one compiled call (≈ 15 ns a number) and gives the same bytes as the
printf-style template it is made from, ``fmt % values``:

* ``%.Pg`` (P ≤ 9): the number scaled to P digits by one correctly rounded power of
  ten and one multiplication or division, so the scaled value is within 3·10⁻⁷ of the
  exact one for P ≤ 9 (2⁻⁵² relative, twice). Where its fraction lies within 10⁻⁶ of
  a half (the rounding could go either way) or the power of ten is out of range, the
  row is marked and rendered by Python instead, the template itself (about one row in
  10⁴). Otherwise the digits are rounded as CPython rounds them (to nearest; ties never
  reach here) and laid out by the ``g`` rules: fixed for −4 ≤ exponent < P, else
  ``d.ddde±XX``, trailing zeros dropped; ``inf``, ``-inf``, ``0``, ``-0`` as Python
  writes them; nan as the format's ``nan_text`` (an empty CSV cell, JSON ``null``).
* ``%d``: the seconds or nanoseconds of a time column: ``round(t · 10⁹)`` (the MCAP
  log time, :func:`bipedrl.recording.writer._stamps`), floor-divided by 10⁹ and the rest.
* ``%s``: a word column, the code's word from a table (``phase``, ``support``).

Tested equal to the template byte for byte on random numbers of every exponent, the
special values and real metric rows (``tests/test_text.py``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from bipedrl.jit import inline_kernel, kernel

# Kinds of a slot of the template.
LITERAL, NUMBER, SEC, NSEC, WORD = 0, 1, 2, 3, 4

_P10 = np.array([float(f"1e{k}") for k in range(309)])  # correctly rounded powers of ten
_I10 = np.array([10**k for k in range(19)], dtype=np.int64)
_SLOT = re.compile(r"%(?:\.(\d+)g|d|s)")
_MAX_NUMBER = 24  # bytes of the longest %.9g, "-1.23456789e-308" (16), with room


@dataclass(frozen=True)
class Slot:
    """What fills one ``%`` of the template: ``kind`` (NUMBER / SEC / NSEC / WORD) of the
    row's column ``col``; WORD: the words of the column's codes."""

    kind: int
    col: int
    words: tuple[str, ...] = ()


class RowFormat:
    """One text per row of a batch: ``fmt % values`` with ``values`` from ``slots``, then
    every ``nan`` replaced by ``nan_text`` — compiled (see the module)."""

    def __init__(self, fmt: str, slots: Sequence[Slot], nan_text: str = "nan"):
        parts = _SLOT.split(fmt)  # literal, precision (or None), literal, ...
        specs = list(_SLOT.finditer(fmt))
        if any("%" in lit for lit in parts[::2]):
            raise ValueError("a format takes %.Pg, %d and %s only (no other %, no %%)")
        if len(specs) != len(slots):
            raise ValueError(f"{len(specs)} slots in the format, {len(slots)} sources")
        self.fmt, self.slots, self.nan_text = fmt, tuple(slots), nan_text
        lit = bytearray()
        lo, hi, kind, col, prec, word0 = [], [], [], [], [], []
        words: list[bytes] = []
        for i, (m, s) in enumerate(zip(specs, slots, strict=True)):
            lo.append(len(lit))
            lit += parts[2 * i].encode("ascii")
            hi.append(len(lit))
            spec = m.group(0)
            want = {"%d": (SEC, NSEC), "%s": (WORD,)}.get(spec, (NUMBER,))
            if s.kind not in want:
                raise ValueError(f"slot {i}: {spec} cannot take kind {s.kind}")
            kind.append(s.kind)
            col.append(s.col)
            prec.append(int(m.group(1)) if m.group(1) else 0)
            if s.kind == NUMBER and not 1 <= prec[-1] <= 9:
                raise ValueError(f"slot {i}: precision {prec[-1]} outside 1..9 "
                                 "(the bound of the rounding's error)")
            word0.append(len(words))
            words += [w.encode("ascii") for w in s.words]
        lo.append(len(lit))
        lit += parts[-1].encode("ascii")
        hi.append(len(lit))
        kind.append(LITERAL)
        col.append(0)
        prec.append(0)
        word0.append(0)
        self._lit = np.frombuffer(bytes(lit) or b"\0", dtype=np.uint8).copy()
        self._ops = np.array([lo, hi, kind, col, prec, word0], dtype=np.int64)
        width = max([len(w) for w in words] + [1])
        self._words = np.zeros((max(len(words), 1), width), dtype=np.uint8)
        self._wlen = np.zeros(max(len(words), 1), dtype=np.int64)
        for k, w in enumerate(words):
            self._words[k, :len(w)] = np.frombuffer(w, dtype=np.uint8)
            self._wlen[k] = len(w)
        self._nan = np.frombuffer(nan_text.encode("ascii") or b"\0", dtype=np.uint8).copy()
        self._nan_len = len(nan_text)
        self._row_max = len(lit) + sum(
            _MAX_NUMBER if k in (NUMBER, SEC, NSEC) else width for k in kind[:-1]) + 1
        if any(c < 0 for c in col):
            raise ValueError("negative column")

    # --- the reference: the template itself ---------------------------------------------
    def values(self, row: Sequence[float]) -> tuple:
        """The values the template takes for one row (a list of floats)."""
        out: list = []
        for s in self.slots:
            x = row[s.col]
            if s.kind == NUMBER:
                out.append(x)
            elif s.kind == WORD:
                out.append(s.words[int(x)])
            else:
                ns = int(round(x * 1e9))
                out.append(ns // 1_000_000_000 if s.kind == SEC else ns % 1_000_000_000)
        return tuple(out)

    def python(self, row: Sequence[float]) -> bytes:
        """One row's text by the template in Python (the fallback and the tests' reference)."""
        return (self.fmt % self.values(row)).replace("nan", self.nan_text).encode("ascii")

    # --- compiled -----------------------------------------------------------------------
    def render(self, batch: np.ndarray) -> tuple[bytes, np.ndarray]:
        """The texts of every row of ``batch`` (n, columns) back to back, and their offsets
        (n + 1): row r is ``text[offsets[r]:offsets[r + 1]]``."""
        B = np.ascontiguousarray(batch, dtype=np.float64)
        n = len(B)
        if n and self._ops[3].max() >= B.shape[1]:
            raise ValueError(f"column {self._ops[3].max()} outside a row of {B.shape[1]}")
        for s in self.slots if n else ():
            x = B[:, s.col]
            if s.kind == WORD and not (np.all(x >= 0) and np.all(x < len(s.words))):
                raise ValueError(f"column {s.col}: a code outside its {len(s.words)} words")
            if s.kind in (SEC, NSEC) and not np.all(np.abs(x) < 1e9):
                raise ValueError(f"column {s.col}: a time that is not finite (or over 10⁹ s)")
        buf = np.empty(max(n * self._row_max, 1), dtype=np.uint8)
        starts = np.empty(n + 1, dtype=np.int64)
        bad = np.zeros(n, dtype=np.bool_)
        _render(B, B.view(np.int64), self._lit, self._ops, self._words, self._wlen, self._nan,
                self._nan_len, buf, starts, bad)
        text = buf[:starts[n]].tobytes()
        if not bad.any():
            return text, starts
        pieces, rows = [], B.tolist()
        for r in range(n):
            pieces.append(self.python(rows[r]) if bad[r] else text[starts[r]:starts[r + 1]])
        offsets = np.zeros(n + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([len(p) for p in pieces])
        return b"".join(pieces), offsets


@inline_kernel
def _decompose(x, biased, prec):  # pragma: no cover - compiled
    """``x`` ≠ 0, finite, rounded to ``prec`` significant digits: (1, digits u without their
    trailing zeros, their number nd, decimal exponent e); (2, …) for ±inf; (3, …) where the
    rounding cannot be decided in double precision (the caller falls back). Scalars only:
    a helper that takes arrays pays their reference counting at every call."""
    a = abs(x)
    if a == np.inf:
        return 2, np.uint64(0), 0, 0
    if biased == 0:
        return 3, np.uint64(0), 0, 0  # subnormal: Python writes it
    # a in [2^(biased-1023), 2^(biased-1022)): log10 a within 0.302 above the estimate
    e = int(math.floor((biased - 1023) * 0.30102999566398120))
    lo, hi = _P10[prec - 1], _P10[prec]
    s = 0.0
    found = False
    for _ in range(3):  # the estimate may be one low (or high, next to a power of ten)
        k = prec - 1 - e
        if k > 308 or k < -308:
            return 3, np.uint64(0), 0, 0
        s = a * _P10[k] if k >= 0 else a / _P10[-k]
        if s < lo:
            e -= 1
        elif s >= hi:
            e += 1
        else:
            found = True
            break
    if not found:
        return 3, np.uint64(0), 0, 0
    f = s - math.floor(s)
    if abs(f - 0.5) < 1e-6:
        return 3, np.uint64(0), 0, 0  # too close to a tie to round in double precision
    N = int(math.floor(s + 0.5))
    if N >= _I10[prec]:
        N //= 10
        e += 1
    # Unsigned divisions by the constant 10 are one multiplication; signed ones cost 3×.
    u = np.uint64(N)
    ten = np.uint64(10)
    nd = prec
    while nd > 1:
        q = u // ten
        if u - q * ten != 0:
            break
        u = q
        nd -= 1
    return 1, u, nd, e


@inline_kernel
def _n_digits(v):  # pragma: no cover - compiled
    """Decimal digits of the int 0 ≤ v < 10¹⁸."""
    k = 1
    while k < 18 and v >= _I10[k]:
        k += 1
    return k


@kernel
def _render(B, bits, lit, ops, words, wlen, nan, nan_len, buf, starts, bad):  # pragma: no cover
    """Every row of ``B`` by the template ``ops`` (rows: literal lo, hi, kind, column,
    precision, first word) into ``buf``; ``starts`` (n + 1) the rows' offsets; ``bad[r]``
    where a number of row r could not be rounded here (its text is then incomplete).
    One body: the writing is not split into helpers (see :func:`_decompose`)."""
    pos = 0
    n_ops = ops.shape[1]
    ten = np.uint64(10)
    zero = np.uint64(48)
    for r in range(B.shape[0]):
        starts[r] = pos
        for o in range(n_ops):
            for i in range(ops[0, o], ops[1, o]):
                buf[pos] = lit[i]
                pos += 1
            kind = ops[2, o]
            if kind == LITERAL:
                continue
            x = B[r, ops[3, o]]
            if kind == WORD:
                w = ops[5, o] + int(x)
                for i in range(wlen[w]):
                    buf[pos + i] = words[w, i]
                pos += wlen[w]
                continue
            if kind != NUMBER:  # the seconds or nanoseconds of round(t · 1e9), as %d
                ns = int(np.rint(x * 1e9))
                sec = ns // 1_000_000_000
                v = sec if kind == SEC else ns - sec * 1_000_000_000
                if v < 0:
                    buf[pos] = 45  # '-'
                    pos += 1
                    v = -v
                k = _n_digits(v)
                u = np.uint64(v)
                for i in range(pos + k - 1, pos - 1, -1):
                    q = u // ten
                    buf[i] = u - q * ten + zero
                    u = q
                pos += k
                continue
            if x != x:
                for i in range(nan_len):
                    buf[pos + i] = nan[i]
                pos += nan_len
                continue
            if x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0):
                buf[pos] = 45  # '-'
                pos += 1
            if x == 0.0:
                buf[pos] = 48
                pos += 1
                continue
            prec = ops[4, o]
            st, u, nd, e = _decompose(x, (bits[r, ops[3, o]] >> 52) & 0x7FF, prec)
            if st == 2:
                buf[pos], buf[pos + 1], buf[pos + 2] = 105, 110, 102  # inf
                pos += 3
                continue
            if st == 3:
                bad[r] = True
                continue
            # The g layout: ["0." zeros] digits [with a point after `point` of them]
            # [zeros] ["e" sign exponent].
            fixed = -4 <= e < prec
            point = (e + 1 if fixed else 1) if nd > (e + 1 if fixed else 1) else 0
            if fixed and e < 0:
                point = 0
                buf[pos], buf[pos + 1] = 48, 46  # "0."
                pos += 2
                for i in range(-e - 1):
                    buf[pos + i] = 48
                pos += -e - 1
            width = nd + (1 if point > 0 else 0)
            for i in range(nd - 1, -1, -1):
                q = u // ten
                buf[pos + i + (1 if 0 < point <= i else 0)] = u - q * ten + zero
                u = q
            if point > 0:
                buf[pos + point] = 46  # '.'
            pos += width
            if fixed:
                if e >= 0 and nd < e + 1:  # an integer with trailing zeros
                    for i in range(e + 1 - nd):
                        buf[pos + i] = 48
                    pos += e + 1 - nd
                continue
            ae = -e if e < 0 else e
            buf[pos], buf[pos + 1] = 101, (45 if e < 0 else 43)  # e-, e+
            pos += 2
            if ae >= 100:
                buf[pos] = 48 + ae // 100
                pos += 1
            buf[pos], buf[pos + 1] = 48 + (ae // 10) % 10, 48 + ae % 10
            pos += 2
    starts[B.shape[0]] = pos
