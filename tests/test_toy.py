"""Toy balance plant of issue 6: the sign of P_dr, determinism, resume, learning."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from bipedrl.balance.zmp import zmp_deviation
from bipedrl.config import Config
from bipedrl.control.pd import posture_pd
from bipedrl.experiment.toy import ankle_torque, nominal_forces, run_toy
from bipedrl.sim.base import TerrainConfig
from bipedrl.sim.footpad import ContactConfig
from bipedrl.sim.toy import ToyConfig, ToyPlant


def _cfg(kind="garic", episodes=2, duration=0.6, **comp) -> Config:
    c = Config(name="toy_balance", plant="toy", episodes=episodes, duration=duration)
    c.contact.kind = "footpad"
    c.terrain.slope_x_deg, c.terrain.slope_y_deg = 3.0, 1.0
    c.controller.name = "tracking_rl"
    cc = c.controller.compensator
    cc.kind, cc.garic.rule_base, cc.distribution = kind, "zero", "ankle"
    g = cc.garic
    g.torque_scale, g.input_scale, g.sigma_scale, g.update_every = 150.0, 30.0, 20.0, 100
    g.error_scale = [0.2, 2.0]
    for k, v in comp.items():  # the compensator's own keys, else the learner's
        setattr(cc if k in ("kind", "distribution", "load") else g, k, v)
    c.recording.mcap = False
    return c


def _held_response(P: np.ndarray, n: int = 2500, k_on: int = 300) -> np.ndarray:
    """(n, 2) ΔM on flat ground when P_dr = P is held from step k_on (flat posture PD)."""
    cfg = Config(name="t", plant="toy")
    toy = ToyConfig()
    pl = ToyPlant(toy, ContactConfig(kind="footpad"), TerrainConfig(), 0.001)
    try:
        pl.reset()
        F0, _ = nominal_forces(toy, pl.params)
        g = pl.params.geometry
        out = np.empty((n, 2))
        for k in range(n):
            s = pl.sense()
            out[k] = zmp_deviation(s.sole_forces, F0, g.l1, g.l2, g.l3)[:2]
            pl.apply(ankle_torque(s.q, s.dq, P if k >= k_on else np.zeros(2), cfg))
            pl.step()
    finally:
        pl.close()
    return out


@pytest.mark.parametrize("axis", [0, 1])
def test_held_positive_request_raises_the_ground_moment(axis):
    """A held P_dr > 0 about x (y) raises M_x (M_y) in steady state — ZMP to +y (−x) — while
    the first milliseconds go the other way (the inverted pendulum is non-minimum phase)."""
    P = np.zeros(2)
    P[axis] = 20.0
    dM = _held_response(P)
    base = dM[200:300, axis].mean()
    assert dM[305:330, axis].mean() - base < -2.0  # instant: foot pushed against the ground
    assert dM[1000:2500, axis].mean() - base > 0.5  # held: the body leans, COM moves
    other = 1 - axis
    assert abs(dM[1000:2500, other].mean() - dM[200:300, other].mean()) < 0.5


def test_flat_ground_nominal_matches_the_settled_forces():
    toy = ToyConfig()
    pl = ToyPlant(toy, ContactConfig(kind="footpad"), TerrainConfig(), 0.001)
    try:
        pl.reset()
        F = []
        for _ in range(300):
            s = pl.sense()
            F.append(s.sole_forces)
            pl.apply(posture_pd(s.q, s.dq, toy.kp, toy.kd))
            pl.step()
        F0, _ = nominal_forces(toy, pl.params)
        assert np.allclose(np.mean(F, axis=0), F0, atol=0.03 * F0.max())
        assert abs(np.sum(F0) - pl.mass * 9.81) < 1e-6
    finally:
        pl.close()


def _ring(kd_trunk: float, n: int = 1500) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q (n, 2), dq (n, 2), dq_gyro (n, 2) on flat ground after a 0.02 rad pitch offset."""
    cfg = Config(name="t", plant="toy")
    cfg.toy.kd_trunk = kd_trunk  # type: ignore[attr-defined]  # the loop reads it if present
    pl = ToyPlant(cfg.toy, ContactConfig(kind="footpad"), TerrainConfig(), 0.001)
    try:
        pl.reset(np.array([0.0, 0.02]))
        out = np.empty((n, 6))
        for k in range(n):
            s = pl.sense()
            out[k] = (*s.q, *s.dq, *s.dq_gyro)
            pl.apply(ankle_torque(s.q, s.dq, np.zeros(2), cfg, s.dq_gyro))
            pl.step()
    finally:
        pl.close()
    return out[:, :2], out[:, 2:4], out[:, 4:]


def test_trunk_gyro_rates_match_the_joint_rates_and_damp_the_pendulum():
    """dq_gyro is dq with the foot taken as still (equal up to the pad rocking), and the
    tracking PD's velocity term on it damps the 1.2 Hz pendulum mode (ζ ≈ 0.45 vs ≈ 0.03)."""
    q0, dq0, g0 = _ring(0.0)
    q1, _, _ = _ring(200.0)
    assert np.abs(g0[:, 1] - dq0[:, 1]).mean() < 0.1 * np.abs(dq0[:, 1]).max()
    amp = lambda q: np.ptp(q[-300:, 1])  # noqa: E731  peak-to-peak of the last 0.3 s
    assert amp(q0) > 0.5 * np.ptp(q0[:300, 1])  # undamped: still ringing after 1.5 s
    assert amp(q1) < 0.1 * np.ptp(q1[:300, 1])  # damped


def test_same_seed_same_learning_curve(tmp_path):
    a = run_toy(_cfg(), tmp_path / "a", in_process_writer=True)
    b = run_toy(_cfg(), tmp_path / "b", in_process_writer=True)
    La, Lb = (pd.read_csv(tmp_path / n / "learning.csv") for n in ("a", "b"))
    cols = ["zmp_err_rms", "r_fraction", "sigma_mean", "r_hat_mean", "v_mean"]
    assert np.array_equal(La[cols].to_numpy(), Lb[cols].to_numpy())
    assert a["zmp_err_rms_x"] == b["zmp_err_rms_x"]
    for f in ("metrics.csv", "summary.csv", "policy.pt", "episode_first.csv", "episode_last.csv"):
        assert (tmp_path / "a" / f).exists()


def test_policy_reload_continues_the_curve(tmp_path):
    run_toy(_cfg(episodes=3), tmp_path / "full", in_process_writer=True)
    run_toy(_cfg(episodes=2), tmp_path / "first", in_process_writer=True)
    run_toy(_cfg(episodes=1, load=str(tmp_path / "first" / "policy.pt")), tmp_path / "rest",
            in_process_writer=True)
    full = pd.read_csv(tmp_path / "full" / "learning.csv")
    rest = pd.read_csv(tmp_path / "rest" / "learning.csv")
    cols = ["zmp_err_rms", "r_fraction", "sigma_mean", "r_hat_mean", "v_mean"]
    assert np.allclose(full[cols].to_numpy()[2], rest[cols].to_numpy()[0], rtol=0, atol=1e-12)


def test_short_learning_run_from_zero_rules_reduces_the_zmp_error(tmp_path):
    """GARIC from an all-zero rule base on the 3°/1° slope (the experiment's learner settings):
    within 10 episodes of 2 s the ZMP error falls to ≤ 0.8 × the first episode's, without a
    fall, and the SAM's σ (eq. 8) shrinks with |R̂|. Fails with lr_actor = 0 (no learning)."""
    cfg = _cfg(episodes=10, duration=2.0, torque_scale=100.0, input_scale=200.0,
               sigma_scale=30.0, update_every=500, lr_actor=0.3, lr_critic=0.1,
               lr_antecedent=0.0, lam=0.9, error_scale=[0.04, 0.04])
    cfg.balance.zmp_error_limit = 0.04
    cfg.balance.reinforcement = "binary"
    run_toy(cfg, tmp_path, in_process_writer=True)
    L = pd.read_csv(tmp_path / "learning.csv")
    err = L["zmp_err_rms"].to_numpy()
    assert (L["status"] == "completed").all()
    assert err[-4:].mean() <= 0.8 * err[0]
    assert L["sigma_mean"].to_numpy()[-4:].mean() < 0.5 * L["sigma_mean"].iloc[0]
