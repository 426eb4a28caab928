"""Sect. 3.3: ZMP formula, COP, wrench ↔ corner forces, support polygon, safety zones."""

from __future__ import annotations

import numpy as np
import pytest
from reference_kernels import foot_cop, in_zone, support_polygon, zone_level

from bipedrl.balance.polygon import SafetyZones, convex_hull, signed_distance
from bipedrl.balance.zmp import corner_forces_from_wrench, zmp_deviation, zmp_world
from bipedrl.robot.params import RobotParams

GEO = RobotParams().geometry
L1, L2, L3 = GEO.l1, GEO.l2, GEO.l3  # 0.08, 0.17, 0.12 m
XY = RobotParams().sole_sensor_positions()[:, :2]  # (4, 2) F1..F4


def test_nominal_loads_give_zero_deviation() -> None:
    F0 = np.array([150.0, 150.0, 70.0, 70.0])
    dMx, dMy, Fr, dx, dy = zmp_deviation(F0, F0, L1, L2, L3)
    assert dMx == 0.0 and dMy == 0.0 and dx == 0.0 and dy == 0.0 and Fr == 440.0
    # left/right symmetric extra load: no lateral shift
    dMx, _, _, _, dy = zmp_deviation(F0 + [10, 10, 5, 5], F0, L1, L2, L3)
    assert dMx == 0.0 and dy == 0.0


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_hand_computed_deviation(sign: float) -> None:
    F0 = np.array([100.0, 100.0, 100.0, 100.0])
    # More on the toes (sign +) or the heel (sign −): Δx = ±l·dF/F_r forward/backward.
    dF = sign * 20.0
    F = F0 + np.array([-dF, -dF, dF, dF])
    dMx, dMy, Fr, dx, dy = zmp_deviation(F, F0, L1, L2, L3)
    # Σ x ΔF = (l2 + l1)·2·dF; true moment about +y is minus that.
    assert np.isclose(dMy, -(L1 + L2) * 2 * dF)
    assert np.isclose(dx, (L1 + L2) * 2 * dF / 400.0)  # +0.025 m for sign +
    assert np.sign(dx) == sign and dy == 0.0 and dMx == 0.0
    # More on the left edge (2, 4) for sign +: Δy = l3·dF/F_r to the left.
    F = F0 + np.array([-dF, dF, -dF, dF])
    dMx, dMy, Fr, dx, dy = zmp_deviation(F, F0, L1, L2, L3)
    assert np.isclose(dMx, L3 / 2 * 4 * dF) and np.isclose(dy, L3 / 2 * 4 * dF / 400.0)
    assert np.sign(dy) == sign and np.isclose(dx, 0.0)
    # Δ equals the COP shift when F_r = F_r⁰.
    assert np.allclose(foot_cop(F, XY) - foot_cop(F0, XY), [dx, dy])


def test_deviation_matches_cop_shift_for_random_loads() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        F0 = rng.uniform(10, 300, 4)
        dF = rng.normal(0, 20, 4)
        dF -= dF.mean()  # same total
        F = F0 + dF
        _, _, _, dx, dy = zmp_deviation(F, F0, L1, L2, L3)
        assert np.allclose(foot_cop(F, XY) - foot_cop(F0, XY), [dx, dy])


def test_unloaded_sole_has_no_zmp() -> None:
    _, _, Fr, dx, dy = zmp_deviation(np.zeros(4), np.zeros(4), L1, L2, L3)
    assert Fr == 0.0 and np.isnan(dx) and np.isnan(dy)
    assert np.all(np.isnan(foot_cop(np.zeros(4), XY)))
    assert np.all(np.isnan(zmp_world(np.zeros((2, 4, 3)), np.zeros((2, 4)))))


def test_foot_cop_of_known_loads() -> None:
    assert np.allclose(foot_cop([1, 0, 0, 0], XY), [-L1, -L3 / 2])
    assert np.allclose(foot_cop([0, 0, 0, 5], XY), [L2, L3 / 2])
    assert np.allclose(foot_cop([1, 1, 1, 1], XY), [(L2 - L1) / 2, 0.0])
    # 3/4 of the load on the toes: x = 0.75 l2 − 0.25 l1
    assert np.allclose(foot_cop([1, 1, 3, 3], XY), [0.75 * L2 - 0.25 * L1, 0.0])


def test_wrench_to_corners_round_trip() -> None:
    rng = np.random.default_rng(1)
    for _ in range(50):
        Fz = rng.uniform(100, 800)
        cop = np.array([rng.uniform(-0.02, 0.1), rng.uniform(-0.02, 0.02)])  # well inside
        Mx, My = Fz * cop[1], -Fz * cop[0]  # true moments of the reaction
        F = corner_forces_from_wrench(Fz, Mx, My, XY)
        assert np.all(F > 0)
        assert np.isclose(F.sum(), Fz)
        assert np.allclose(foot_cop(F, XY), cop)
        # planar deflection of a rigid sole on equal springs: F affine in (x, y)
        c = np.linalg.lstsq(np.c_[np.ones(4), XY], F, rcond=None)[0]
        assert np.allclose(np.c_[np.ones(4), XY] @ c, F)


def test_wrench_outside_sole_warns_and_never_pulls() -> None:
    Fz = 500.0
    cop = np.array([0.16, 0.055])  # near the left toe corner
    with pytest.warns(RuntimeWarning):
        F = corner_forces_from_wrench(Fz, Fz * cop[1], -Fz * cop[0], XY)
    assert np.all(F >= 0.0) and np.isclose(F.sum(), Fz)
    assert np.allclose(foot_cop(F, XY), cop, atol=1e-9)  # still inside the 3-corner triangle


def test_zmp_world_both_feet() -> None:
    left = np.c_[XY + [0.0, 0.1], np.zeros(4)]
    right = np.c_[XY + [0.0, -0.1], np.zeros(4)]
    pts = np.stack([left, right])  # (2, 4, 3)
    f = np.full((2, 4), 100.0)
    assert np.allclose(zmp_world(pts, f), [(L2 - L1) / 2, 0.0])
    f[1] = 0.0  # SSP on the left
    assert np.allclose(zmp_world(pts, f), [(L2 - L1) / 2, 0.1])
    # Slope: corners on a plane tilted about y; the ZMP is the world (x, y) of the point of
    # the plane, whatever small penetration along the normal the corners have.
    a = np.radians(5.0)
    n = np.array([np.sin(a), 0.0, np.cos(a)])
    R = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    on_plane = pts @ R.T
    assert np.allclose(R[:, 2], n)
    f = np.full((2, 4), 100.0)
    z_plane = zmp_world(on_plane, f, normal=n)
    assert np.allclose(zmp_world(on_plane - 0.002 * n, f, normal=n), z_plane)
    assert np.allclose(z_plane, (R @ [(L2 - L1) / 2, 0.0, 0.0])[:2])


def test_hull_of_two_footprints() -> None:
    left = XY + [0.0, 0.1]
    right = XY + [0.1, -0.1]  # right foot 0.1 m ahead
    H = convex_hull(np.vstack([left, right, [[0.05, 0.0]]]))  # an interior point too
    expect = {(-L1, 0.1 - L3 / 2), (-L1, 0.1 + L3 / 2), (L2, 0.1 + L3 / 2),
              (0.1 - L1, -0.1 - L3 / 2), (0.1 + L2, -0.1 - L3 / 2), (0.1 + L2, -0.1 + L3 / 2)}
    got = {tuple(np.round(v, 12)) for v in H}
    assert got == {tuple(np.round(v, 12)) for v in expect}
    # counter-clockwise: positive area (shoelace)
    area = 0.5 * np.sum(H[:, 0] * np.roll(H[:, 1], -1) - np.roll(H[:, 0], -1) * H[:, 1])
    assert area > 0
    pts = np.stack([np.c_[left, np.zeros(4)], np.c_[right, np.zeros(4)]])
    assert np.allclose(support_polygon(pts, [True, True]), H)
    ssp = support_polygon(pts, [True, False])
    assert len(ssp) == 4 and np.allclose(np.sort(ssp, axis=0), np.sort(left, axis=0))
    assert support_polygon(pts, np.zeros((2, 4), bool)).shape == (0, 2)


def test_signed_distance_inside_outside_edge() -> None:
    sq = convex_hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    assert np.isclose(signed_distance([0.5, 0.5], sq), 0.5)
    assert np.isclose(signed_distance([0.9, 0.5], sq), 0.1)
    assert np.isclose(signed_distance([1.0, 0.3], sq), 0.0)
    assert np.isclose(signed_distance([1.5, 0.5], sq), -0.5)
    assert np.isclose(signed_distance([2.0, 2.0], sq), -np.sqrt(2))  # nearest is a vertex
    assert np.isclose(signed_distance([0.5, 3.0], convex_hull(np.array([[0, 0], [1, 0]]))),
                      -3.0)
    assert np.isnan(signed_distance([np.nan, 0.0], sq))


def test_safety_zones_nested() -> None:
    z = SafetyZones()
    foot = convex_hull(XY)
    rng = np.random.default_rng(2)
    pts = rng.uniform([-0.1, -0.08], [0.2, 0.08], (500, 2))
    for q in pts:
        a, b, c = (in_zone(q, foot, m) for m in z.margins())
        assert (not a or b) and (not b or c), "Z0 ⊂ Z1 ⊂ Z2"
        assert not c or signed_distance(q, foot) > 0
    centre = [(L2 - L1) / 2, 0.0]
    assert zone_level(centre, foot, z) == 0
    assert zone_level([L2 - 0.03, 0.0], foot, z) == 1
    assert zone_level([L2 - 0.015, 0.0], foot, z) == 2
    assert zone_level([L2 - 0.005, 0.0], foot, z) == 3
    assert zone_level([L2 + 0.005, 0.0], foot, z) == 4
    with pytest.raises(ValueError):
        SafetyZones(z0=0.01, z1=0.02, z2=0.03)


def test_foot_wrench_of_known_corner_forces() -> None:
    """State.foot_wrench: force sum and moment about the sole centre of known corner loads."""
    from bipedrl.robot.params import RobotParams
    from bipedrl.state import State

    xy = RobotParams().sole_sensor_positions()
    pts = np.stack([xy, xy + [0.0, -0.2, 0.0]])  # (2, 4, 3) two soles on z = 0
    f = np.zeros((2, 4, 3))
    f[0, :, 2] = [100.0, 100.0, 300.0, 300.0]  # toe-heavy left foot
    f[1, 0] = [5.0, 0.0, 50.0]
    s = State(t=0.0, q=np.zeros(18), dq=np.zeros(18), base_pos=np.zeros(3),
              base_quat=np.array([0, 0, 0, 1.0]), base_lin_vel=np.zeros(3),
              base_ang_vel=np.zeros(3), sole_forces=f[..., 2], corner_points=pts,
              corner_forces=f)
    w = s.foot_wrench()
    np.testing.assert_allclose(w[0, :3], [0, 0, 800.0])
    c = xy.mean(axis=0)
    # My = −Σ (x − x_c) F_z: toe-heavy -> negative moment about +y; symmetric in y -> Mx = 0
    np.testing.assert_allclose(w[0, 3:], [0.0, -np.sum((xy[:, 0] - c[0]) * f[0, :, 2]), 0.0],
                               atol=1e-12)
    np.testing.assert_allclose(w[1, :3], [5.0, 0.0, 50.0])
