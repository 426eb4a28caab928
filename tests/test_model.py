"""The controller's model (Pinocchio) against PyBullet (the plant's engine) as an oracle.

Conventions mapped here (and nowhere in library code):
* PyBullet's floating-base mass matrix orders the base DOFs [angular, linear] in
  the base (local) frame; Pinocchio orders them [linear, angular], local frame.
* PyBullet's floating-base ``calculateInverseDynamics`` is not used: at a rotated
  base its joint torques disagree with every convention we tried (a known bug).
  Instead h is checked through forward dynamics: PyBullet steps once with known
  torques (semi-implicit Euler, so (v⁺ − v)/dt is exactly its acceleration), and
  h_pb = S τ − M_pb v̇_pb is compared with Pinocchio's h.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest
from reference_kernels import standing_pelvis_height

from bipedrl.model.dynamics import NV, RobotModel
from bipedrl.robot.joints import URDF_JOINTS
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import write_urdf
from bipedrl.state import State

TOL = 1e-9  # relative agreement asked of model vs plant
G = 9.81  # m/s², Pinocchio's default gravity magnitude (PyBullet set to the same)
PB_PERM = np.r_[3, 4, 5, 0, 1, 2, 6:NV]  # Pinocchio index -> PyBullet index of the same DOF


@pytest.fixture(scope="module")
def urdf(tmp_path_factory):
    return str(write_urdf(RobotParams(), tmp_path_factory.mktemp("urdf") / "biped.urdf"))


@pytest.fixture(scope="module")
def model():
    return RobotModel(RobotParams())


@pytest.fixture
def pb(urdf):
    """A PyBullet DIRECT world with the floating robot, no ground, no damping."""
    cid = p.connect(p.DIRECT)
    body = p.loadURDF(urdf, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
    rev = [i for i in range(p.getNumJoints(body, physicsClientId=cid))
           if p.getJointInfo(body, i, physicsClientId=cid)[2] == p.JOINT_REVOLUTE]
    names = tuple(p.getJointInfo(body, i, physicsClientId=cid)[1].decode() for i in rev)
    assert names == URDF_JOINTS
    for i in [-1, *range(p.getNumJoints(body, physicsClientId=cid))]:
        p.changeDynamics(body, i, linearDamping=0, angularDamping=0, jointDamping=0,
                         physicsClientId=cid)
    p.setGravity(0, 0, -G, physicsClientId=cid)
    yield cid, body, rev
    p.disconnect(cid)


def _random_joints(rng: np.random.Generator, pb_world) -> np.ndarray:
    """(18,) angles well inside the joint limits (PyBullet enforces limits by constraints)."""
    cid, body, rev = pb_world
    lo = np.array([p.getJointInfo(body, i, physicsClientId=cid)[8] for i in rev])
    hi = np.array([p.getJointInfo(body, i, physicsClientId=cid)[9] for i in rev])
    return rng.uniform(np.maximum(lo + 0.1, -0.6), np.minimum(hi - 0.1, 0.6))


def _random_state(rng: np.random.Generator, qj: np.ndarray) -> State:
    quat = rng.normal(size=4)
    return State(
        t=0.0, q=qj, dq=rng.normal(size=18), base_pos=rng.normal(size=3) + [0, 0, 2],
        base_quat=quat / np.linalg.norm(quat), base_lin_vel=rng.normal(size=3),
        base_ang_vel=rng.normal(size=3), sole_forces=np.zeros((2, 4)),
        corner_points=np.zeros((2, 4, 3)), corner_forces=np.zeros((2, 4, 3)),
    )


def _set_pb(pb_world, s: State) -> None:
    cid, body, rev = pb_world
    p.resetBasePositionAndOrientation(body, s.base_pos, s.base_quat, physicsClientId=cid)
    p.resetBaseVelocity(body, s.base_lin_vel, s.base_ang_vel, physicsClientId=cid)
    for k, j in enumerate(rev):
        p.resetJointState(body, j, s.q[k], s.dq[k], physicsClientId=cid)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-12))


def test_total_mass_and_joint_order(model):
    assert model.total_mass == pytest.approx(78.66, abs=1e-9)
    assert tuple(model.model.names[2:]) == URDF_JOINTS
    wrong = RobotModel(RobotParams().scaled(mass_scale=1.1))
    assert wrong.total_mass == pytest.approx(1.1 * 78.66, abs=1e-9)


def test_floating_base_mass_matrix_matches_pybullet(model, pb):
    cid, body, _ = pb
    rng = np.random.default_rng(0)
    for _ in range(5):
        s = _random_state(rng, _random_joints(rng, pb))
        _set_pb(pb, s)
        M_pb = np.array(p.calculateMassMatrix(body, list(s.q), physicsClientId=cid))
        model.update(s)
        assert np.allclose(model.M, model.M.T, atol=0)
        assert _rel(model.M, M_pb[np.ix_(PB_PERM, PB_PERM)]) < TOL


def test_fixed_base_M_and_h_match_pybullet(urdf):
    """Fixed base: PyBullet's inverse dynamics is reliable; compare M and h directly."""
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(urdf, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                          physicsClientId=cid)
        p.setGravity(0, 0, -G, physicsClientId=cid)
        m = pin.buildModelFromUrdf(urdf)
        d = m.createData()
        assert tuple(m.names[1:]) == URDF_JOINTS
        rng = np.random.default_rng(1)
        for _ in range(5):
            q, dq = rng.uniform(-0.5, 0.5, 18), rng.normal(size=18)
            M_pb = np.array(p.calculateMassMatrix(body, list(q), physicsClientId=cid))
            h_pb = np.array(p.calculateInverseDynamics(body, list(q), list(dq), [0.0] * 18,
                                                       physicsClientId=cid))
            M = pin.crba(m, d, q)
            M = np.triu(M) + np.triu(M, 1).T
            assert _rel(M, M_pb) < TOL
            assert _rel(pin.nonLinearEffects(m, d, q, dq), h_pb) < TOL
    finally:
        p.disconnect(cid)


@pytest.mark.parametrize("dt", [1e-3, 1e-4])
def test_floating_base_h_and_forward_dynamics_match_pybullet(model, pb, dt):
    """One semi-implicit Euler step of PyBullet with known torques, no contact.

    Tolerance: 1e-9 relative on h (what the step's round-off allows: agreement
    seen is ~1e-13 at dt = 1e-3).
    """
    cid, body, rev = pb
    p.setTimeStep(dt, physicsClientId=cid)
    rng = np.random.default_rng(2)
    for _ in range(4):
        s = _random_state(rng, _random_joints(rng, pb))
        tau = 20.0 * rng.normal(size=18)  # N·m
        _set_pb(pb, s)
        M_pb = np.array(p.calculateMassMatrix(body, list(s.q), physicsClientId=cid))
        M_pb = M_pb[np.ix_(PB_PERM, PB_PERM)]
        p.setJointMotorControlArray(body, rev, p.VELOCITY_CONTROL, forces=[0.0] * 18,
                                    physicsClientId=cid)
        p.setJointMotorControlArray(body, rev, p.TORQUE_CONTROL, forces=list(tau),
                                    physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        v1, w1 = (np.array(x) for x in p.getBaseVelocity(body, physicsClientId=cid))
        dq1 = np.array([js[1] for js in p.getJointStates(body, rev, physicsClientId=cid)])
        # PyBullet's accelerations, world frame -> Pinocchio's local coordinates:
        # d/dt(R v_loc) = R (v̇_loc + ω_loc × v_loc),  d/dt(R ω_loc) = R ω̇_loc
        model.update(s)
        R = model.data.oMi[1].rotation
        v_loc, w_loc = model.v_pin[:3], model.v_pin[3:6]
        a_pb = np.r_[R.T @ (v1 - s.base_lin_vel) / dt - np.cross(w_loc, v_loc),
                     R.T @ (w1 - s.base_ang_vel) / dt, (dq1 - s.dq) / dt]
        h_pb = np.r_[np.zeros(6), tau] - M_pb @ a_pb
        assert _rel(model.h, h_pb) < TOL
        assert _rel(model.forward_dynamics(s, tau), a_pb) < TOL


def test_foot_poses_match_pybullet(model, pb):
    cid, body, rev = pb
    rng = np.random.default_rng(3)
    feet = [rev[5], rev[11]]  # left/right ankle_roll -> child link is the foot
    assert [p.getJointInfo(body, j, physicsClientId=cid)[12].decode() for j in feet] == [
        "left_foot", "right_foot"]
    for _ in range(3):
        s = _random_state(rng, _random_joints(rng, pb))
        _set_pb(pb, s)
        pos, rot = model.foot_poses(s)
        for k, j in enumerate(feet):
            ls = p.getLinkState(body, j, computeForwardKinematics=True, physicsClientId=cid)
            assert np.allclose(pos[k], ls[4], atol=1e-12)
            assert np.allclose(rot[k], np.array(p.getMatrixFromQuaternion(ls[5])).reshape(3, 3),
                               atol=1e-12)


def test_corner_jacobians_match_finite_differences(model):
    rng = np.random.default_rng(4)
    eps = 1e-6
    for _ in range(3):
        s = _random_state(rng, rng.uniform(-0.5, 0.5, 18))
        model.update(s)
        J = model.J_corners  # (8, 3, 24)
        assert np.allclose(model.corner_pos, model.corner_positions(s), atol=1e-14)
        q0 = model.q_pin.copy()
        for _ in range(4):
            dv = rng.normal(size=NV)
            pts = []
            for sign in (1.0, -1.0):
                q = pin.integrate(model.model, q0, sign * eps * dv)
                s2 = State(**{**s.__dict__, "base_pos": q[:3], "base_quat": q[3:7], "q": q[7:]})
                pts.append(model.corner_positions(s2).reshape(8, 3))
            fd = (pts[0] - pts[1]) / (2 * eps)
            assert np.abs(J @ dv - fd).max() < 1e-7 * max(1.0, np.abs(fd).max())
        f = rng.normal(size=(2, 4, 3))
        assert np.allclose(model.contact_generalized_force(f),
                           np.einsum("cij,ci->j", J, f.reshape(8, 3)), atol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.7])
def test_static_force_balance_standing(model, yaw):
    """Standing still at q = 0: the 6 base rows of M·0 + h = S P + Jᵀ f are met by
    vertical corner forces f ≥ 0 summing to m·g (the joint rows then give P)."""
    params = RobotParams()
    quat = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
    s = State(t=0.0, q=np.zeros(18), dq=np.zeros(18),
              base_pos=np.array([0.3, -0.2, standing_pelvis_height(params)]), base_quat=quat,
              base_lin_vel=np.zeros(3), base_ang_vel=np.zeros(3), sole_forces=np.zeros((2, 4)),
              corner_points=np.zeros((2, 4, 3)), corner_forces=np.zeros((2, 4, 3)))
    model.update(s)
    assert np.allclose(model.corner_pos[..., 2], 0.0, atol=1e-12)  # soles on the ground z = 0
    A = model.J_corners[:, 2, :6].T  # (6, 8): base rows, vertical corner forces
    fz, *_ = np.linalg.lstsq(A, model.h[:6], rcond=None)  # minimum-norm solution
    assert np.abs(A @ fz - model.h[:6]).max() < 1e-9 * np.abs(model.h[:6]).max()
    assert np.all(fz > 0.0)
    assert fz.sum() == pytest.approx(model.total_mass * G, rel=1e-12)
    f = np.zeros((8, 3))
    f[:, 2] = fz
    P = (model.h - model.contact_generalized_force(f.reshape(2, 4, 3)))[6:]  # N·m
    assert np.all(np.isfinite(P))


def test_foot_velocity_matches_pybullet(model, pb):
    """J_foot v_pin = PyBullet's foot-frame twist: checks the world -> local base-twist map
    (the base linear velocity cancels out of h, so only kinematics can catch its mistakes)."""
    cid, body, rev = pb
    rng = np.random.default_rng(5)
    feet = [rev[5], rev[11]]
    for _ in range(3):
        s = _random_state(rng, _random_joints(rng, pb))
        _set_pb(pb, s)
        model.update(s)
        for k, j in enumerate(feet):
            ls = p.getLinkState(body, j, computeLinkVelocity=True, computeForwardKinematics=True,
                                physicsClientId=cid)
            # PyBullet gives the velocity of the link's COM; move it to the link frame origin
            com = np.array(ls[0]) - np.array(ls[4])
            v_origin = np.array(ls[6]) - np.cross(ls[7], com)
            twist = model.J_feet[k] @ model.v_pin  # (6,) [v_origin, ω], world axes
            assert np.allclose(twist[:3], v_origin, atol=1e-10)
            assert np.allclose(twist[3:], ls[7], atol=1e-10)


def test_com_matches_pybullet(model, pb):
    cid, body, rev = pb
    rng = np.random.default_rng(6)
    s = _random_state(rng, _random_joints(rng, pb))
    _set_pb(pb, s)
    masses = [p.getDynamicsInfo(body, i, physicsClientId=cid)[0]
              for i in range(-1, p.getNumJoints(body, physicsClientId=cid))]
    coms = [p.getBasePositionAndOrientation(body, physicsClientId=cid)[0]] + [
        p.getLinkState(body, i, computeForwardKinematics=True, physicsClientId=cid)[0]
        for i in range(p.getNumJoints(body, physicsClientId=cid))]
    com_pb = np.average(np.array(coms), axis=0, weights=masses)
    assert np.allclose(model.com(s), com_pb, atol=1e-12)


def test_recorder_rows_kinematics_equal_one_configuration_at_a_time() -> None:
    """BodyModel.com_rows and frames_rows (the recorder's COM and /tf, a batch of rows at a
    time) give the bits of Pinocchio called on each row's configuration alone."""
    from bipedrl.model.kinematics import BodyModel

    kin = BodyModel(RobotParams())
    names = [f.name for f in kin.model.frames if f.type == pin.FrameType.BODY]
    fids = [kin.model.getFrameId(n, pin.FrameType.BODY) for n in names]
    rng = np.random.default_rng(3)
    n = 12
    pos, quat = rng.standard_normal((n, 3)), rng.standard_normal((n, 4))
    q = rng.uniform(-0.6, 0.6, (n, 18))
    com = kin.com_rows(pos, quat, q)
    P, Q = kin.frames_rows(names, pos, quat, q)
    for k in range(n):
        x = pin.neutral(kin.model)
        x[:3], x[3:7], x[kin.iq] = pos[k], quat[k] / np.linalg.norm(quat[k]), q[k]
        assert np.array_equal(com[k], pin.centerOfMass(kin.model, kin.data, x, False))
        pin.framesForwardKinematics(kin.model, kin.data, x)
        for i, fid in enumerate(fids):
            M = kin.data.oMf[fid]
            assert np.array_equal(P[k, i], M.translation)
            assert np.array_equal(Q[k, i], pin.Quaternion(M.rotation).coeffs())
