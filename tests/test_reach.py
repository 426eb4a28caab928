"""The pelvis height for the measured ground (``controller.stabilizer.reach_ratio``,
:mod:`bipedrl.control.qref.reach`): zero on flat ground, the plan's legs within reach on a known
slope, the reach model that of q_ref's leg IK, and a smooth ramp to the new height."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bipedrl.control.qref.reach import (
    ground_rotation,
    leg_geometry,
    leg_targets,
    pelvis_drop,
    reach_ratios,
    smoothstep,
)
from bipedrl.control.qref.targets import leg_kernel
from bipedrl.gait.ik import hip_offsets
from bipedrl.robot.params import RobotParams


@pytest.fixture(scope="module")
def geo():
    from bipedrl.config import compose
    from bipedrl.experiment.gaitcache import plan_cached
    from bipedrl.gait.config import gait_for_run

    cfg = compose(["experiment=flat_walk"]).validate()
    params = RobotParams()
    gait = plan_cached(params, gait_for_run(cfg.gait, cfg.dt, cfg.duration))
    links = params.links
    legs = (links["thigh"].length, links["shin"].length, links["ankle"].length)
    return leg_geometry(gait, hip_offsets(params), legs, params.geometry.ankle_height)


def _normal(g1_deg: float, g2_deg: float) -> np.ndarray:
    n = np.array([-math.tan(math.radians(g1_deg)), -math.tan(math.radians(g2_deg)), 1.0])
    return n / np.linalg.norm(n)


@pytest.mark.parametrize("ratio", [0.98, 0.99, 1.0])
def test_flat_ground_needs_no_lowering(geo, ratio: float) -> None:
    """On flat ground the plan's own legs stay within reach (0.976 of L1 + L2) and the pelvis
    keeps its nominal height: δ is exactly 0."""
    n = np.array([0.0, 0.0, 1.0])
    assert reach_ratios(geo, n).max() < 0.98
    assert pelvis_drop(geo, n, ratio) == 0.0


@pytest.mark.parametrize("g1, g2", [(5.0, 0.0), (3.0, -3.0), (5.0, 3.0), (-5.0, 3.0)])
@pytest.mark.parametrize("ratio", [0.98, 0.99])
def test_on_a_slope_the_lowered_legs_are_within_reach(geo, g1, g2, ratio) -> None:
    """On a known slope whose plan leaves a leg beyond ``ratio`` (on the 5° uphill beyond full
    reach), the pelvis lowered by δ brings every leg of the walk, each sample, to at most
    ``ratio`` of L1 + L2 — and just that (some leg is at ``ratio``: δ is the least)."""
    n = _normal(g1, g2)
    before = reach_ratios(geo, n).max()
    assert before > ratio
    if g1 == 5.0:
        assert before > 1.0  # the trailing leg of the 5° uphill is out of reach
    d = pelvis_drop(geo, n, ratio)
    assert 0.0 < d < 0.05
    after = reach_ratios(geo._replace(base=geo.base - np.array([0.0, 0.0, d])), n)
    assert after.max() == pytest.approx(ratio, abs=1e-9)


def test_the_reach_model_is_that_of_q_refs_leg_ik(geo) -> None:
    """The IK targets of :func:`leg_targets` are those of q_ref's compiled leg IK: a leg the
    model puts beyond full reach is unreachable for ``leg_kernel``, one within it is solved,
    along the whole 5° uphill walk (pelvis upright, foot on the plane)."""
    n = _normal(5.0, 2.0)
    Rg = ground_rotation(n)
    assert np.allclose(Rg[:, 2], n) and np.allclose(Rg.T @ Rg, np.eye(3))
    assert np.allclose(Rg[:, 0] @ np.array([0.0, 1.0, 0.0]), 0.0, atol=0.01)  # no yaw
    L1, L2, L3 = geo.legs
    r = reach_ratios(geo, n)
    d = leg_targets(geo, n)
    out = np.empty(6)
    checked = 0
    for k in range(0, r.shape[0], 7):
        for i in (0, 1):
            if abs(r[k, i] - 1.0) < 1e-3:
                continue  # at the boundary the two may round either way
            # the ankle (foot frame) back from the IK target: leg_kernel moves it again
            hip = geo.hips[i]
            p_p = np.zeros(3)
            pitch = -math.asin(Rg[2, 0])
            hr = math.atan2(d[k, i, 1], -d[k, i, 2])
            sx, sz = -L3 * math.sin(pitch), -L3 * math.cos(pitch) + L3
            ankle = hip + d[k, i] + np.array([sx, -math.sin(hr) * sz, math.cos(hr) * sz])
            ok = leg_kernel(hip, np.eye(3), p_p, ankle, Rg, L1, L2, L3, out)
            assert ok == (r[k, i] < 1.0)
            checked += 1
    assert checked > 1000 and (r > 1.0).any()


def test_the_ramp_is_smooth_and_ends_at_the_new_height() -> None:
    """The smoothstep: 0 → 1 monotone with zero slope at both ends (C¹: no velocity jump of
    the pelvis target), its largest slope 1.5 / T."""
    s = np.array([smoothstep(x) for x in np.linspace(-0.5, 1.5, 2001)])
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= 0.0)
    ds = np.diff(s) / (2.0 / 2000)
    assert ds.max() == pytest.approx(1.5, rel=1e-3)
    assert ds[:500].max() == 0.0 and ds[-500:].max() == 0.0
    assert smoothstep(1e-3) < 1e-5 and 1.0 - smoothstep(1.0 - 1e-3) < 1e-5


def _walk(tmp_path, *over: str):
    from test_qref import _built, _loop

    cfg, b = _built(tmp_path, "controller=hybrid", *over)
    drops: list[float] = []

    def each(k, s, ctrl, drops=drops):
        drops.append(ctrl.qref.pelvis_drop)

    qr = b.controller.qref
    _loop(cfg, b, 1400, each)
    return cfg, qr, np.array(drops)


def test_q_ref_lowers_the_pelvis_on_the_uphill_only(tmp_path) -> None:
    """In the walk (``hybrid``), δ solved from the feet latched at the start: 0 on flat ground
    and with ``reach_ratio`` off; on the 5° uphill the least δ for the plane the soles
    measure (20–40 mm), reached along the ramp by its end and held, the pelvis target moving
    at most 1.5 δ / T per second (the smoothstep's steepest)."""
    _, _, flat = _walk(tmp_path / "flat", "experiment=flat_walk")
    assert np.all(flat == 0.0)
    _, _, off = _walk(tmp_path / "off", "experiment=slope_walk", "terrain.slope_x_deg=5",
                      "terrain.slope_y_deg=0", "controller.stabilizer.reach_ratio=0")
    assert np.all(off == 0.0)
    cfg, qr, up = _walk(tmp_path / "up", "experiment=slope_walk", "terrain.slope_x_deg=5",
                        "terrain.slope_y_deg=0")
    c = cfg.controller.stabilizer
    assert c.reach_ratio > 0.0  # on in hybrid
    n = qr._reach_n
    assert n is not None and np.degrees(np.arccos(n[2])) == pytest.approx(5.0, abs=0.3)
    n_T = int(round(c.reach_ramp / cfg.dt))
    assert up[0] == 0.0 and 0.02 < up[n_T] < 0.04
    assert up[n_T] == pytest.approx(pelvis_drop(qr._reach_geo, n, c.reach_ratio), abs=1e-12)
    assert np.all(up[n_T:] == up[n_T])
    assert np.all(np.diff(up) >= 0.0)
    assert np.abs(np.diff(up)).max() <= 1.5 * up[n_T] / c.reach_ramp * cfg.dt * 1.001
