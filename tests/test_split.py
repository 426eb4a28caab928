"""Double support at the force level (bipedrl/control/qref/split.py): the split of the desired
ZMP over both feet sums to the desired wrench and keeps each CoP inside its sole; the force
difference control moves the feet the way that closes the force error."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest

from bipedrl.control.qref.cop import cop_target
from bipedrl.control.qref.settings import SETTINGS
from bipedrl.control.qref.split import force_difference, split_wrench

RNG = np.random.default_rng(27)


def _sole(cx: float, cy: float) -> np.ndarray:
    """(4, 3) corner points of a 0.22 × 0.12 m sole centred at (cx, cy)."""
    return np.array([[cx + sx * 0.11, cy + sy * 0.06, 0.0]
                     for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1))])


@pytest.mark.parametrize("trial", range(20))
def test_split_sums_to_the_desired_wrench_and_keeps_each_cop_in_its_sole(trial: int) -> None:
    P = [_sole(0.2 + RNG.uniform(-0.1, 0.1), 0.1), _sole(RNG.uniform(-0.1, 0.1), -0.1)]
    margin = 0.015
    c = np.empty((2, 2))
    for i in range(2):
        F0 = RNG.uniform(0.0, 200.0, 4)
        cop_target(F0, P[i], RNG.normal(0.0, 0.05, 2), 2.0, margin, c[i])
        lo, hi = P[i][:, :2].min(axis=0) + margin, P[i][:, :2].max(axis=0) - margin
        assert np.all(c[i] >= lo - 1e-12) and np.all(c[i] <= hi + 1e-12)  # inside the sole
    F, f_min = RNG.uniform(500.0, 1000.0), 50.0
    # a desired ZMP between the two CoPs (and off their line): the split's ZMP is its
    # projection on the segment, the forces sum to F
    a_true = RNG.uniform(0.1, 0.9)
    u = c[0] - c[1]
    p_d = a_true * c[0] + (1 - a_true) * c[1] + RNG.normal(0.0, 0.01) * np.array([-u[1], u[0]])
    F_d = np.empty(2)
    a = split_wrench(c, p_d, F, f_min, F_d)
    assert F_d.sum() == pytest.approx(F, rel=1e-12) and np.all(F_d >= f_min)
    assert a == pytest.approx(a_true, abs=1e-9)
    zmp = (F_d[0] * c[0] + F_d[1] * c[1]) / F
    assert np.dot(zmp - p_d, u) == pytest.approx(0.0, abs=1e-9)  # p_d's projection
    # a desired ZMP beyond the front foot: all but f_min on it, the sum still F
    a = split_wrench(c, c[0] + 2.0 * u, F, f_min, F_d)
    assert F_d[1] == pytest.approx(f_min) and F_d.sum() == pytest.approx(F, rel=1e-12)


def _record(k_dfz: float):
    st = np.zeros(1, SETTINGS)[0]
    st["dt"], st["k_dfz"], st["tau_dfz"], st["tau_dfz_swing"], st["dfz_max"] = \
        1e-3, k_dfz, 1.0, 0.05, 0.01
    return st


class _Mem(NamedTuple):
    dfz: np.ndarray  # (2,) m, as in q_ref's Memory


def test_force_difference_lowers_the_foot_that_carries_too_little() -> None:
    mem = _Mem(np.zeros(2))
    st = _record(6e-5)
    for _ in range(10):  # the left foot should carry 600 N, carries 400 N
        force_difference(np.array([600.0, 400.0]), np.array([400.0, 600.0]), True, st, mem)
    assert mem.dfz[0] < 0.0 < mem.dfz[1]  # left down, right up along the normals
    assert mem.dfz[0] == pytest.approx(-mem.dfz[1])
    for _ in range(10000):  # bounded
        force_difference(np.array([800.0, 200.0]), np.array([200.0, 800.0]), True, st, mem)
    assert mem.dfz[1] - mem.dfz[0] == pytest.approx(0.01)
    for _ in range(1000):  # outside double support it leaks (0.05 s)
        force_difference(np.zeros(2), np.array([0.0, 800.0]), False, st, mem)
    assert abs(mem.dfz[1] - mem.dfz[0]) < 1e-9
