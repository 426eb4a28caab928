"""The batched balance columns (bipedrl.recording.balance, polygon.signed_distance_batch) against
the one-point reference functions and hand-computed rows (Sect. 3.3, Fig. 3)."""

from __future__ import annotations

import numpy as np
import pytest
import reference_kernels

from bipedrl.balance.polygon import (
    convex_hull,
    signed_distance,
    signed_distance_batch,
)
from bipedrl.recording.balance import derive_balance
from bipedrl.recording.columns import COL, N_METRICS
from bipedrl.robot.params import RobotParams

SOLE = RobotParams().sole_sensor_positions()[:, :2]  # (4, 2) F1..F4 in the foot frame, m


def _feet(rng: np.random.Generator) -> np.ndarray:
    """(8, 2) corners of two soles at random poses (yaw ±0.5 rad, stance up to ±0.4 m)."""
    out = []
    for _ in range(2):
        a = rng.uniform(-0.5, 0.5)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        out.append(SOLE @ R.T + rng.uniform(-0.4, 0.4, 2))
    return np.concatenate(out)


def _reference(P: np.ndarray, mask: np.ndarray, z: np.ndarray) -> float:
    pts = P[mask]
    if len(pts) < 3 or not np.isfinite(z).all():
        return float("nan")
    return signed_distance(z, convex_hull(pts))


def test_batch_equals_reference_on_random_cases() -> None:
    rng = np.random.default_rng(12345)
    n = 600
    P = np.stack([_feet(rng) for _ in range(n)])  # (n, 8, 2)
    mask = np.ones((n, 8), bool)
    kind = rng.integers(0, 4, n)  # 0 both feet, 1 left only, 2 right only, 3 random corners
    mask[kind == 1, 4:] = False
    mask[kind == 2, :4] = False
    rand = rng.random((n, 8)) < 0.7
    mask[kind == 3] = rand[kind == 3]
    centre = np.array([P[i][mask[i]].mean(0) if mask[i].any() else np.zeros(2)
                       for i in range(n)])
    z = centre + rng.normal(0, 0.15, (n, 2))  # inside and outside
    z[::37] = np.nan  # no ZMP
    got = signed_distance_batch(P, mask, z)
    want = np.array([_reference(P[i], mask[i], z[i]) for i in range(n)])
    assert np.array_equal(np.isnan(got), np.isnan(want))
    ok = np.isfinite(want)
    assert ok.sum() > 400 and (want[ok] < 0).sum() > 50 and (want[ok] > 0).sum() > 50
    assert np.allclose(got[ok], want[ok], atol=1e-12)


def test_compiled_batch_equals_its_numpy_form_to_the_bit() -> None:
    """The compiled rows (what the writer uses) against the numpy form they replace: the same
    floats, sign of zero included (metrics.csv writes the margin at 9 digits)."""
    rng = np.random.default_rng(7)
    n = 3000
    P = np.stack([_feet(rng) for _ in range(n)])
    mask = rng.random((n, 8)) < 0.8
    z = P[np.arange(n), rng.integers(0, 8, n)] + rng.normal(0, 0.1, (n, 2))
    z[:50] = P[:50, 0]  # on a corner: the margin is 0
    z[::41] = np.nan
    got = signed_distance_batch(P, mask, z)
    want = reference_kernels.signed_distance_batch(P, mask, z)
    same = (got == want) & (np.signbit(got) == np.signbit(want))
    assert np.all(same | (np.isnan(got) & np.isnan(want)))
    assert np.isfinite(want).sum() > 2000


def test_batch_hand_cases() -> None:
    """One foot at the origin: the sole is x ∈ [−0.08, 0.17], y ∈ [−0.06, 0.06]."""
    P = np.concatenate([SOLE, SOLE + [0.0, -0.2]])  # left at y = 0, right 0.2 m to the right
    one = np.array([True] * 4 + [False] * 4)
    both = np.ones(8, bool)
    cases = [  # (mask, z, expected margin)
        (one, [0.045, 0.0], 0.06),  # centre: nearest edges are the sides
        (one, [0.16, 0.0], 0.01),  # 1 cm behind the toe edge
        (one, [0.20, 0.0], -0.03),  # 3 cm beyond the toe
        (one, [0.20, 0.10], -np.hypot(0.03, 0.04)),  # beyond the corner
        (both, [0.045, -0.1], 0.125),  # DSP: between the feet; heel and toe 0.125 m away
        (both, [0.045, 0.07], -0.01),  # 1 cm outside the left edge
    ]
    for m, z, want in cases:
        got = signed_distance_batch(P[None], m[None], np.array(z, float)[None])[0]
        assert got == pytest.approx(want, abs=1e-12), (m.sum(), z)
    # Fewer than 3 points, or collinear: no area, nan.
    line = np.zeros(8, bool)
    line[[0, 1]] = True
    assert np.isnan(signed_distance_batch(P[None], line[None], np.zeros((1, 2)))[0])


def _row(F: np.ndarray, corners: np.ndarray, zmp0: tuple[float, float]) -> np.ndarray:
    r = np.full(N_METRICS, np.nan)
    r[COL["F1_left"]: COL["F1_left"] + 8] = F.ravel()
    for i, s in enumerate(("left", "right")):
        for k in range(4):
            r[COL[f"corner_x_{s}_{k + 1}"]] = corners[i, k, 0]
            r[COL[f"corner_y_{s}_{k + 1}"]] = corners[i, k, 1]
    r[COL["zmp0_x"]], r[COL["zmp0_y"]] = zmp0
    return r


def test_derive_balance_hand_rows() -> None:
    left = SOLE + [0.0, 0.1]
    right = SOLE + [0.0, -0.1]
    corners = np.stack([left, right])  # (2, 4, 2)
    W = 771.6
    rows = np.stack([
        # 1. both feet, equal loads: ZMP at the middle of the 8 corners (0.045, 0).
        _row(np.full((2, 4), W / 8), corners, (0.045, 0.0)),
        # 2. left foot only, toes (F3, F4) carry 3/4: x = (−0.08·1 + 0.17·3)/4 = 0.1075.
        _row(np.array([[W / 8, W / 8, 3 * W / 8, 3 * W / 8], [0, 0, 0, 0]]), corners,
             (0.045, 0.1)),
        # 3. left foot, outer edge (F2, F4 at y = 0.16) only: ZMP on the edge, margin 0.
        _row(np.array([[0, W / 2, 0, W / 2], [0, 0, 0, 0]]), corners, (0.045, 0.1)),
        # 4. no load: no ZMP.
        _row(np.zeros((2, 4)), corners, (0.0, 0.0)),
        # 5. right foot loaded 0.5 N in total (< CONTACT_MIN_N), left foot carries the rest.
        _row(np.array([[W / 4] * 4, [0.125] * 4]), corners, (0.045, 0.1)),
    ])
    derive_balance(rows, z1_margin=0.025, zmp_error_limit=0.02)
    zx, zy = rows[:, COL["zmp_x"]], rows[:, COL["zmp_y"]]
    margin, zone = rows[:, COL["zmp_margin"]], rows[:, COL["in_safety_zone"]]
    R = rows[:, COL["R"]]
    assert (zx[0], zy[0]) == pytest.approx((0.045, 0.0), abs=1e-12)
    assert margin[0] == pytest.approx(0.125, abs=1e-12)  # heel and toe (outer sides: 0.16)
    assert zone[0] == 1.0 and R[0] == 0.0
    assert (zx[1], zy[1]) == pytest.approx((0.1075, 0.1), abs=1e-12)
    assert margin[1] == pytest.approx(0.06, abs=1e-12)  # sides at ±0.06 from y = 0.1
    assert rows[1, COL["zmp_err_x"]] == pytest.approx(0.0625, abs=1e-12)
    assert R[1] == 1.0  # |error| 62.5 mm > 20 mm
    assert zy[2] == pytest.approx(0.16, abs=1e-12) and margin[2] == pytest.approx(0, abs=1e-12)
    assert zone[2] == 0.0  # on the edge: outside Z1
    assert np.isnan(zx[3]) and np.isnan(margin[3]) and R[3] == 1.0  # no ZMP is a penalty
    # 5: the nearly unloaded right foot is not part of the support polygon (left foot only).
    assert margin[4] == pytest.approx(0.06 - abs(zy[4] - 0.1), abs=1e-6)
