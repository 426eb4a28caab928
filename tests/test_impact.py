"""P3, the impact-force PI at the landing foot (eq. 11–14): gains, the switch K, the wrench it
measures, the direction it acts in, and what it does to a real landing."""

from __future__ import annotations

import numpy as np
import pytest

from bipedrl.control.impact import AXES, ImpactController, impact_gains
from bipedrl.model.dynamics import RobotModel
from bipedrl.robot.urdf import foot_sole_offset
from bipedrl.state import Reference, State

DT = 1e-3


def test_pole_placement_and_axes() -> None:
    g = impact_gains(6.0, 0.8, ["fz", "my"], 0.05, 400.0, 60.0)
    on = [AXES.index("fz"), AXES.index("my")]
    assert np.allclose(g.kpf[on], 2 * 0.8 * 6.0) and np.allclose(g.kif[on], 36.0)
    off = [i for i in range(6) if i not in on]
    assert not g.kpf[off].any() and not g.kif[off].any()
    # f(s) = s² + k_pf s + k_if has its roots at −ζω ± ω√(ζ²−1)
    r = np.roots([1.0, g.kpf[2], g.kif[2]])
    assert np.allclose(sorted(abs(r)), [6.0, 6.0]) and np.all(r.real < 0)
    with pytest.raises(ValueError, match="axes"):
        impact_gains(6.0, 1.0, ["fq"], 0.05, 1.0, 1.0)
    with pytest.raises(ValueError):
        impact_gains(-1.0, 1.0, ["fz"], 0.05, 1.0, 1.0)


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel()


def _state(model: RobotModel, t: float, support: str, fz_right: float) -> State:
    """The robot standing with bent knees (a straight leg cannot move its foot vertically),
    the right sole's four corners pressed by fz_right/4."""
    from bipedrl.experiment.build import standing_posture

    z = np.zeros
    s = State(t=t, q=standing_posture(0.4), dq=z(18), base_pos=np.array([0, 0, 1.0]),
              base_quat=np.array([0, 0, 0, 1.0]), base_lin_vel=z(3), base_ang_vel=z(3),
              sole_forces=z((2, 4)), corner_points=z((2, 4, 3)), corner_forces=z((2, 4, 3)),
              support=support)  # type: ignore[arg-type]
    model.update(s)
    s.corner_points = model.corner_pos.copy()
    s.corner_forces[1, :, 2] = fz_right / 4
    s.sole_forces[1] = fz_right / 4
    return s


def _controller(model: RobotModel, **kw) -> ImpactController:
    args = dict(omega_n=6.0, zeta=1.0, axes=["fz"], window=0.05, f_max=400.0, m_max=60.0) | kw
    return ImpactController(model, impact_gains(**args), DT,  # type: ignore[arg-type]
                            foot_sole_offset(model.params))


def test_sole_wrench_of_a_centred_load(model: RobotModel) -> None:
    """Four equal corner forces: F = their sum; the moment about the sole origin is that of the
    load at the corners' centroid."""
    p3 = _controller(model)
    s = _state(model, 0.0, "double", 800.0)
    F = p3.sole_wrench(s, 1)
    assert np.allclose(F[:3], [0, 0, 800.0])
    sole = model.foot_pos[1] + model.foot_rot[1] @ foot_sole_offset(model.params)
    c = s.corner_points[1].mean(axis=0) - sole
    assert np.allclose(F[3:], np.cross(c, [0, 0, 800.0]), atol=1e-9)


def test_switch_K_window_and_direction(model: RobotModel) -> None:
    p3 = _controller(model)
    ref = Reference(q0=np.zeros(18), dq0=np.zeros(18), ddq0=np.zeros(18))  # F0 = 0
    p3.reset_episode()
    # swing: the right foot in the air, K = 0, no torque
    assert not p3.torques(_state(model, 0.0, "left", 0.0), ref).any()
    assert p3.K == 0.0
    taus, Fc = [], []
    for k in range(1, 80):  # touch-down at t = 1 ms with an excess load of 500 N
        tau = p3.torques(_state(model, k * DT, "double", 500.0), ref)
        taus.append(tau)
        Fc.append(p3.F_c[2])
    taus_a = np.array(taus)
    n_on = int(round(0.05 / DT))
    assert np.abs(taus_a[:n_on]).max() > 0 and not taus_a[n_on:].any()  # K only in the window
    Fc_a = np.array(Fc)
    assert np.all(Fc_a[:n_on - 1] < 0)  # F_c = −∫Q: the foot is pushed away from the ground
    # the ramp of K brings F_c back to 0 by the end of the window (no step)
    tail = np.abs(Fc_a[n_on - 10:n_on])
    assert np.all(np.diff(tail) < 0) and tail[-1] < 0.1 * np.abs(Fc_a).max()
    # the torques only move the right leg
    right = [i for i, n in enumerate(model.model.names[2:]) if n.startswith("right_")]
    others = [i for i in range(18) if i not in right]
    assert not taus_a[:, others].any()
    # P3 = −Ĵ_jᵀ F_c: the virtual work of the torques on a foot motion along +z is positive
    J = model.J_feet[1][:, 6:]  # (6, 18)
    dq_up = np.linalg.pinv(J) @ np.array([0, 0, 1.0, 0, 0, 0])
    assert float(taus_a[10] @ dq_up) > 0


def test_a_missing_load_presses_the_foot_down(model: RobotModel) -> None:
    p3 = _controller(model)
    p3.reset_episode()
    ref = Reference(q0=np.zeros(18), dq0=np.zeros(18), ddq0=np.zeros(18),
                    F0_landing=np.array([0, 0, 600.0, 0, 0, 0]))
    p3.torques(_state(model, 0.0, "left", 0.0), ref)
    for k in range(1, 20):
        p3.torques(_state(model, k * DT, "double", 100.0), ref)
    assert p3.F_c[2] > 0  # ΔF_z = −500 N: the correction pushes the foot into the ground


def test_impact_controller_softens_the_landing(tmp_path) -> None:
    """flat_halfstep (P1 only vs P1 + P3, 1.2 s: the landing and the weight transfer): the
    strike peak of the landing foot (steps.py: within 30 ms of the measured touch-down) and the
    largest ZMP error fall (measured 207 → 179 N, −14 %, and 213 → 126 mm; over the first
    100 ms, the weight the body drops onto the leg, 470 → 332 N)."""
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    out = {}
    for c in ("tracking", "tracking_impact"):
        cfg = compose(["experiment=flat_halfstep", f"controller={c}", "duration=1.2"])
        cfg.recording.progress = "off"
        cfg.recording.mcap = False
        out[c] = run(cfg.validate(), tmp_path / c)
    a, b = out["tracking"], out["tracking_impact"]
    assert a["status"] == b["status"] == "completed"
    assert b["impact_peak_fz"] < 0.9 * a["impact_peak_fz"]
    assert b["zmp_err_max"] < 0.8 * a["zmp_err_max"]
    assert b["dq_rms_final"] < 0.005
