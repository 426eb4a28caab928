"""Sect. 4.4, q_ref by whole-body COG balancing: the IK tasks' Jacobians against finite
differences, the compiled least-squares solve against numpy, the COG–ZMP regulator's direction,
the desired-ZMP clip, and what q_ref does on the robot (a contact foot keeps its pose, a late
landing does not throw the robot)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from bipedrl.control.qref import (
    QRefConfig,
    _solve,
    clip_to_polygon,
    desired_zmp,
    ground_plane,
    lipm_step,
    pad_deflection,
    solve_reference,
)
from bipedrl.model.dynamics import NV, RobotModel
from bipedrl.robot.urdf import foot_sole_offset

EPS = 1e-6


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel()


def _random_q(model: RobotModel, rng: np.random.Generator) -> np.ndarray:
    q = pin.neutral(model.model)
    q[:3] = rng.normal(0.0, 0.1, 3)
    quat = pin.Quaternion(pin.exp3(rng.normal(0.0, 0.3, 3)))
    q[3:7] = [quat.x, quat.y, quat.z, quat.w]
    q[7:] = rng.uniform(-0.4, 0.4, NV - 6)
    return q


def _sole(model: RobotModel, data, q: np.ndarray, foot: int) -> tuple[np.ndarray, np.ndarray]:
    pin.forwardKinematics(model.model, data, q)
    M = data.oMi[model.foot_joint_ids[foot]]
    return M.translation + M.rotation @ foot_sole_offset(model.params), M.rotation.copy()


def _fd_columns(f, q: np.ndarray, model: RobotModel) -> np.ndarray:
    """(k, 24) finite-difference Jacobian of f (returns (value, rotation-or-None))."""
    x0, R0 = f(q)
    cols = []
    for i in range(NV):
        dv = np.zeros(NV)
        dv[i] = EPS
        x1, R1 = f(pin.integrate(model.model, q, dv))
        col = (x1 - x0) / EPS
        if R0 is not None:
            col = np.concatenate([col, pin.log3(R1 @ R0.T) / EPS])
        cols.append(col)
    return np.array(cols).T


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_task_jacobians_match_finite_differences(model: RobotModel, seed: int) -> None:
    """Sole (6-D: J_lin − [r]× J_ang, world-aligned), COM and trunk ([0 R 0]: Pinocchio's base
    velocity is in the LOCAL frame) Jacobians at seeded random configurations."""
    from bipedrl.control.qref import Plan, QRefGenerator

    rng = np.random.default_rng(seed)
    q = _random_q(model, rng)
    plan = Plan(dt=1e-3, foot_pos=np.zeros((1, 2, 3)), foot_rot=np.tile(np.eye(3), (1, 2, 1, 1)),
                com=np.zeros((1, 3)), zmp=np.zeros((1, 2)), support=np.array(["double"]))
    gen = QRefGenerator(model, plan, QRefConfig(), 1e-3)
    data = model.model.createData()
    fd_data = model.model.createData()
    pin.computeJointJacobians(model.model, data, q)
    for foot in (0, 1):
        J = gen.sole_jacobian(data, q, foot)
        J_fd = _fd_columns(lambda x, f=foot: _sole(model, fd_data, x, f), q, model)
        assert np.allclose(J, J_fd, atol=1e-5), f"sole Jacobian of foot {foot}"
    Jc = pin.jacobianCenterOfMass(model.model, data, q, False)
    Jc_fd = _fd_columns(lambda x: (pin.centerOfMass(model.model, fd_data, x, False).copy(), None),
                        q, model)
    assert np.allclose(Jc, Jc_fd, atol=1e-5)
    Rb = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
    Jt = np.zeros((3, NV))
    Jt[:, 3:6] = Rb

    def trunk(x):
        return np.zeros(0), pin.Quaternion(x[6], x[3], x[4], x[5]).toRotationMatrix()

    assert np.allclose(Jt, _fd_columns(trunk, q, model), atol=1e-5)


def test_compiled_solve_matches_numpy() -> None:
    rng = np.random.default_rng(3)
    A = rng.normal(size=(17, NV))
    b = rng.normal(size=17)
    w = rng.uniform(0.1, 100.0, 17)
    qdp = rng.normal(size=NV - 6)
    v = _solve(A, b, w, 6, 0.01, qdp, 1e-6)
    assert np.allclose(v, solve_reference(A, b, w, 0.01, qdp, 1e-6), rtol=1e-8, atol=1e-10)


def test_regulator_moves_the_com_the_right_way() -> None:
    """A COM 50 mm behind its nominal place at rest above 0_zmp: the desired ZMP goes behind
    (k_ξ > 0 moves the ZMP the way that pushes the COM forward) and the regulated LIPM brings
    the COM back within 1 mm in 2 s, while with the ZMP held at 0_zmp (k_ξ = 0) it falls away."""
    omega, dt = math.sqrt(9.81 / 1.07), 1e-3
    zmp0 = np.array([0.045, 0.1])
    c0 = zmp0.copy()  # at rest: the nominal COM above the nominal ZMP, ξ_0 = c_0

    def simulate(k_xi: float) -> tuple[np.ndarray, np.ndarray]:
        c, cd = c0 + np.array([-0.05, 0.0]), np.zeros(2)
        p = desired_zmp(zmp0, c + cd / omega, c0, k_xi)
        first = p.copy()
        for _ in range(2000):
            p = desired_zmp(zmp0, c + cd / omega, c0, k_xi)
            c, cd = lipm_step(c, cd, p, omega, dt)
        return first, c

    p_first, c_reg = simulate(2.0)
    assert p_first[0] < zmp0[0] - 0.09  # 2 × 50 mm behind
    assert np.linalg.norm(c_reg - c0) < 1e-3
    _, c_free = simulate(0.0)
    assert c_free[0] < c0[0] - 0.5  # the pendulum falls back


def test_lipm_step_is_exact() -> None:
    omega = 3.0
    c, cd = lipm_step(np.array([0.1]), np.array([0.0]), np.array([0.0]), omega, 0.5)
    assert np.isclose(c[0], 0.1 * math.cosh(1.5)) and np.isclose(cd[0], 0.3 * math.sinh(1.5))


def test_clip_to_polygon_keeps_the_margin() -> None:
    V = np.array([[0.0, 0.0], [0.25, 0.0], [0.25, 0.12], [0.0, 0.12]])  # CCW sole
    assert np.allclose(clip_to_polygon(np.array([0.1, 0.06]), V, 0.02), [0.1, 0.06])
    assert np.allclose(clip_to_polygon(np.array([0.5, 0.06]), V, 0.02), [0.23, 0.06])
    assert np.allclose(clip_to_polygon(np.array([0.5, 0.5]), V, 0.02), [0.23, 0.10])


def test_ground_plane_undoes_the_pad_deflection() -> None:
    """Corners sunk into a 3° slope by their static deflection give back the slope."""
    k, t = 1.25e5, 0.02
    R = pin.exp3(np.array([0.0, -math.radians(3.0), 0.0]))
    n = R[:, 2]
    local = np.array([[-0.08, -0.06, 0], [-0.08, 0.06, 0], [0.17, -0.06, 0], [0.17, 0.06, 0]])
    F = np.array([150.0, 200.0, 250.0, 180.0])
    pts = local @ R.T - pad_deflection(F, k, t)[:, None] * n
    nn, d = ground_plane(pts, F, np.array([0.0, 0.0, 1.0]), k, t)
    assert np.allclose(nn, n, atol=1e-8) and abs(d) < 1e-9


def _run(tmp_path, name: str, *over: str) -> dict:
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    cfg = compose(list(over))
    cfg.recording.progress = "off"
    cfg.recording.mcap = False
    return run(cfg.validate(), tmp_path / name)


def test_contact_foot_keeps_its_pose_and_the_swing_foot_lands(tmp_path) -> None:
    """slope_3deg, P1 tracking q_ref (in-process loop): through the single support the support
    sole of q_ref (the virtual robot) stays within 1 mm of where it stood, the real sole within
    5 mm (its pad is horizontally compliant: measured 3.8 mm), the swing foot lands (50 N) within
    40 ms of the nominal 0.6 s and the robot never leaves the ground."""
    from bipedrl.balance.support import SupportDetector
    from bipedrl.config import compose
    from bipedrl.experiment.build import build, torque_limits

    cfg = compose(["experiment=slope_3deg", "controller=tracking", "controller.qref=true",
                   "controller.qref_method=virtual", "controller.balancing.k_dcm=2"]).validate()
    b = build(cfg, tmp_path)
    plant, ctrl, ref_src = b.plant, b.controller, b.reference
    b.reset()
    ctrl.reset_episode()
    sup, lim, qr = SupportDetector(), torque_limits(cfg), ctrl.qref
    virt, real, fz = [], [], []
    for k in range(800):
        s = plant.sense()
        s.support = sup.update(s.foot_normal_force())
        tau = ctrl.torques(s, ref_src.at(k))
        pin.forwardKinematics(qr.m.model, qr.data, qr.q_v)
        virt.append(qr.sole_pose(qr.data, 0)[0])
        real.append(s.corner_points[0].mean(axis=0))
        fz.append(s.foot_normal_force())
        plant.apply(np.clip(tau, -lim, lim))
        plant.step()
    plant.close()
    virt, real, fz = np.array(virt), np.array(real), np.array(fz)
    ss = slice(0, 550)
    d_virt = np.linalg.norm(virt[ss] - virt[0], axis=1).max()
    d_real = np.linalg.norm(real[ss] - real[0], axis=1).max()
    assert d_virt < 1e-3, f"q_ref's support sole moved {1e3 * d_virt:.2f} mm"
    assert d_real < 5e-3, f"the real support sole moved {1e3 * d_real:.2f} mm"
    td = np.flatnonzero(fz[:, 1] > 50.0)[0] * cfg.dt
    assert abs(td - 0.6) < 0.04
    assert not ((fz[:, 0] < 1.0) & (fz[:, 1] < 1.0)).any()


def test_a_landing_2cm_late_does_not_throw_the_robot(tmp_path) -> None:
    """flat_halfstep with the ground 2 cm lower than planned under the landing foot (the swing
    path ends 2 cm above it): the foot keeps descending at the bounded speed, lands late and
    softly, and the robot stays on the ground. The plan ends with the half-step's double
    support (a longer run would go on with the next step by the clock)."""
    import pandas as pd

    s = _run(tmp_path, "late", "experiment=flat_halfstep", "controller=tracking",
             "controller.qref=true", "controller.qref_method=virtual",
             "controller.balancing.landing_offset=0.02", "duration=1.0",
             "gait.halfstep_ds_tail=0.15")
    assert s["status"] == "completed" and not s["fell"]
    m = pd.read_csv(tmp_path / "late" / "metrics.csv")
    td = m.t[m.fz_right > 50.0].iloc[0]
    assert td > 0.65  # late: the path ended 2 cm up
    after = m[m.t > td]
    assert not ((after.fz_left < 1.0) & (after.fz_right < 1.0)).any()
    assert s["impact_peak_fz"] < 1.3 * 78.66 * 9.81
