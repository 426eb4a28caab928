"""Each leg's force compliance (``controller.stabilizer.leg_damper``,
:mod:`bipedrl.control.qref.compliance`): the yield law on known forces, its leg rates against
the forward kinematics, and the landing it softens."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from bipedrl.control.qref.compliance import YIELD_SIZE, leg_yield
from bipedrl.control.qref.settings import QRefConfig, kernel_settings

DT = 1e-3


def _record(c: float = 2500.0, leak: float = 0.3):
    cfg = QRefConfig(leg_damper=c, leg_damper_leak=leak)
    return kernel_settings(cfg, DT, 3.0, 0.1, (0.4, 0.4, 0.1), (50.0, 20.0, 3))


def _steps(F: np.ndarray, F0: np.ndarray, n: int, st) -> np.ndarray:
    ys = np.zeros(YIELD_SIZE)
    for j in range(n):
        leg_yield(F, F0, ys, st, j == 0)
    return ys


def test_feet_carrying_the_plan_s_share_do_not_yield() -> None:
    """Sensed loads in the plan's proportion (here 2 : 1 of any total): no yield, no rate."""
    F = np.array([[150.0, 150.0, 150.0, 150.0], [75.0, 75.0, 75.0, 75.0]])
    ys = _steps(F, np.array([500.0, 250.0]), 200, _record())
    assert ys[0] == pytest.approx(900.0)  # F̄: the summed force
    assert np.abs(ys[1:]).max() < 1e-12


def test_a_force_beyond_the_share_shortens_that_leg_at_its_damper_rate() -> None:
    """100 N more than its share on the left sole, 100 N less on the right: the left leg
    shortens at 100 N / c, the right lengthens as fast, and each settles where the leak holds
    it, −/+ 100 N · τ_leak / c."""
    c, leak = 2500.0, 0.3
    F = np.array([[125.0] * 4, [75.0] * 4])  # 500 N and 300 N; the plan 400 / 400
    F0 = np.array([400.0, 400.0])
    st = _record(c, leak)
    ys = _steps(F, F0, 1, st)
    assert ys[3] == pytest.approx(-100.0 / c) and ys[4] == pytest.approx(100.0 / c)
    ys = _steps(F, F0, 5000, st)  # 5 s = 17 τ_leak
    assert ys[1] == pytest.approx(-100.0 * leak / c, rel=1e-6)
    assert ys[2] == pytest.approx(100.0 * leak / c, rel=1e-6)
    assert abs(ys[5]) < 1e-6  # no acceleration left, m/s²


def test_the_yield_of_a_force_step_is_fed_forward_as_acceleration() -> None:
    """A step of force on a loaded leg: its rate jumps to −ΔF / c, and the low-passed
    difference of the rate (q̈'s part) carries that jump: ∫ Δz̈ dt → Δż."""
    st = _record()
    F0 = np.array([400.0, 400.0])
    F = np.array([[100.0] * 4, [100.0] * 4])
    ys = np.zeros(YIELD_SIZE)
    leg_yield(F, F0, ys, st, True)
    leg_yield(F, F0, ys, st, False)  # equal loads: at rest
    F[0] += 50.0  # 200 N more on the left sole
    leg_yield(F, F0, ys, st, False)
    assert ys[3] == pytest.approx(-(600.0 - 0.5 * ys[0]) / 2500.0, rel=1e-9)
    acc = ys[5] * DT
    for _ in range(40):
        leg_yield(F, F0, ys, st, False)
        acc += ys[5] * DT
    assert ys[3] < 0.0  # the left leg shortens, the right (now under its share) lengthens
    assert ys[4] > 0.0
    assert acc == pytest.approx(ys[3], rel=0.1)


def _built(tmp_path, *over: str):
    from bipedrl.config import compose
    from bipedrl.experiment.build import build

    cfg = compose(list(over)).validate()
    return cfg, build(cfg, tmp_path)


def test_leg_rates_raise_the_pelvis_over_its_feet(tmp_path) -> None:
    """``dq_dz`` (the held legs' ∂q/∂z of the pelvis target, by a 10 µm forward difference of
    the analytic IK) against the forward kinematics: the legs moved by dq_dz · δ put each
    ankle δ lower under the pelvis (the pelvis raised by δ over feet that stay), to within
    5 % of δ and 1° of the vertical."""
    from bipedrl.model.dynamics import RobotModel

    cfg, b = _built(tmp_path, "experiment=flat_walk", "controller=hybrid",
                    "controller.stabilizer.leg_damper=2500")
    qr = b.controller.qref
    b.reset()
    s = b.plant.sense()
    qr.model.update(s)
    r = qr.reference(s, b.reference.at(0))
    b.plant.close()
    g = np.array(qr.dq_dz)
    assert np.abs(g).max() > 0.5  # rad/m: the knees unbend to raise the pelvis
    model = RobotModel()
    data = model.model.createData()
    delta = 1e-4
    R = qr._R_base[0]

    def ankles(q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(model.model, data,
                              np.concatenate([np.zeros(3), pin.Quaternion(R).coeffs(), q]))
        return np.array([data.oMi[j].translation for j in model.foot_joint_ids])

    q = np.array(r.q0)
    dq = np.zeros(18)
    dq[:12] = g.ravel() * delta
    moved = ankles(q + dq) - ankles(q)
    for i in (0, 1):
        assert moved[i][2] == pytest.approx(-delta, rel=0.05)
        assert np.linalg.norm(moved[i][:2]) < np.tan(np.radians(1.0)) * delta


def _touchdowns(tmp_path, name: str, *over: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    cfg = compose(["experiment=flat_walk", "controller=hybrid", "duration=4.6", *over])
    cfg.recording.progress = "off"
    cfg.recording.mcap = False
    run(cfg.validate(), tmp_path / name, in_process_writer=True)
    return (pd.read_csv(tmp_path / name / "steps.csv"),
            pd.read_csv(tmp_path / name / "metrics.csv"))


def test_the_legs_yield_softens_the_landing_and_damps_the_pads_vertical_mode(tmp_path) -> None:
    """The flat walk's first touch-down with and without the legs' yield: the strike (largest
    sole force in 30 ms) at most 0.6 of it without, the summed sole force's ringing 20–150 ms
    after the touch-down (its standard deviation) at most a third, and the double support's
    |ZMP − p_d| RMS at most half (measured: 285 → 119 N, 87–102 → 12–14 N, 53.5 → 17.0 mm)."""
    seen = {}
    for c in (0.0, 2500.0):
        st, m = _touchdowns(tmp_path, f"c{c:g}", f"controller.stabilizer.leg_damper={c}")
        assert len(st) >= 1
        td = float(st.t_touchdown_s.iloc[0])
        assert abs(td - 4.4) < 0.02
        w = m[(m.t > td + 0.02) & (m.t < td + 0.15)]
        seen[c] = (float(st.peak_fz.iloc[0]), float((w.fz_left + w.fz_right).std()),
                   float(st.zmp_err_rms_dsp_pd.iloc[0]))
    (s0, r0, e0), (s1, r1, e1) = seen[0.0], seen[2500.0]
    assert s1 < 0.6 * s0, seen
    assert r1 < r0 / 3.0, seen
    assert e1 < 0.5 * e0, seen
