"""P1 (eq. 3) in closed loop, on small PyBullet worlds built here (not the project's plant).

Two ground contacts:
* ``pad``: a minimal compliant corner contact written in this test (vertical linear
  spring + damper, never pulling; horizontal spring-damper anchored at touch-down,
  capped by Coulomb friction), applied with ``applyExternalForce``; PyBullet's
  sole-ground collision is off. The forces are computed from the state the
  controller sees, so they are the *measured forces of this control step* — the
  situation of the elastic footpad the controller is designed for.
* ``rigid``: PyBullet's own contact on the sole corner spheres, forces read with
  ``getContactPoints``. These are the forces of the *previous* step (the LCP
  solves them together with the torques), and in double support on rigid ground
  the internal force between the feet is not determined by the state. The
  measured-force law then wanders: seen here (Kp = 400 s⁻², Δq = ±0.03 rad), joint
  errors of 0.02–0.04 rad that do not converge, a pelvis tilt growing from 1.5 s and
  a fall at about 2.3 s — like the forces one step old on the pad. The test only
  asserts the first second.

On the pad, the same law with the forces of the previous step also wanders and
falls at about 2.5 s (checked below), as measured earlier on the elastic footpad.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from bipedrl.control.gains import GainConfig, PolePlacement, gains, joint_gains, per_group
from bipedrl.control.tracking import ComputedTorque, saturate
from bipedrl.model.dynamics import RobotModel
from bipedrl.robot.joints import URDF_INDEX
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import foot_sole_offset, write_urdf
from bipedrl.state import Reference, State

DT = 1e-3  # s, control and simulation step (1 kHz)
G = 9.81  # m/s²
TORQUE_LIMIT = 400.0  # N·m, every joint (test value)


def standing_posture(knee: float = 0.3) -> np.ndarray:
    """(18,) knees bent, feet flat (hip pitch = ankle pitch = −knee/2)."""
    q = np.zeros(18)
    for s in ("left", "right"):
        q[URDF_INDEX[f"{s}_knee"]] = knee
        q[URDF_INDEX[f"{s}_hip_pitch"]] = -knee / 2
        q[URDF_INDEX[f"{s}_ankle_pitch"]] = -knee / 2
    return q


def _empty_state(q: np.ndarray) -> State:
    z = np.zeros
    return State(t=0.0, q=q, dq=z(18), base_pos=z(3), base_quat=np.array([0, 0, 0, 1.0]),
                 base_lin_vel=z(3), base_ang_vel=z(3), sole_forces=z((2, 4)),
                 corner_points=z((2, 4, 3)), corner_forces=z((2, 4, 3)))


class World:
    """PyBullet DIRECT world: flat ground z = 0, the robot standing on it."""

    # pad constants per corner (test values; stable with the explicit 1 ms step)
    K_N, C_N = 2.0e5, 400.0  # N/m, N·s/m  vertical
    K_T, C_T = 5.0e4, 200.0  # N/m, N·s/m  horizontal
    MU = 0.8  # Coulomb friction coefficient

    def __init__(self, params: RobotParams, q_init: np.ndarray, contact: str, tmp_path):
        self.contact = contact
        self.cid = cid = p.connect(p.DIRECT)
        urdf = str(write_urdf(params, tmp_path / f"plant_{contact}.urdf"))
        p.setGravity(0, 0, -G, physicsClientId=cid)
        p.setTimeStep(DT, physicsClientId=cid)
        plane_shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        self.plane = p.createMultiBody(0, plane_shape, physicsClientId=cid)
        self.body = b = p.loadURDF(urdf, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = p.getNumJoints(b, physicsClientId=cid)
        self.rev = [i for i in range(n)
                    if p.getJointInfo(b, i, physicsClientId=cid)[2] == p.JOINT_REVOLUTE]
        for i in [-1, *range(n)]:
            p.changeDynamics(b, i, linearDamping=0, angularDamping=0, jointDamping=0,
                             lateralFriction=self.MU, physicsClientId=cid)
        p.setJointMotorControlArray(b, self.rev, p.VELOCITY_CONTROL, forces=[0.0] * 18,
                                    physicsClientId=cid)
        self.feet = [self.rev[5], self.rev[11]]  # ankle-roll joints: child link = foot
        if contact == "pad":
            for link in self.feet:
                p.setCollisionFilterPair(b, self.plane, link, -1, 0, physicsClientId=cid)
        self.corners = params.sole_sensor_positions() + foot_sole_offset(params)  # (4, 3)
        self.anchor = np.full((2, 4, 2), np.nan)  # horizontal pad anchors, m
        # place the robot with its lowest sole corner on the ground
        z0 = RobotModel(params).corner_positions(_empty_state(q_init))[..., 2].min()
        p.resetBasePositionAndOrientation(b, [0, 0, -z0], [0, 0, 0, 1], physicsClientId=cid)
        for k, j in enumerate(self.rev):
            p.resetJointState(b, j, q_init[k], 0.0, physicsClientId=cid)
        self.t = 0.0
        self.forces = np.zeros((2, 4, 3))

    def close(self) -> None:
        p.disconnect(self.cid)

    def _corners(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions and velocities (2, 4, 3) of the sole corners."""
        pos, vel = np.zeros((2, 4, 3)), np.zeros((2, 4, 3))
        for k, j in enumerate(self.feet):
            ls = p.getLinkState(self.body, j, computeLinkVelocity=True,
                                computeForwardKinematics=True, physicsClientId=self.cid)
            R = np.array(p.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
            r = self.corners @ R.T  # (4, 3) from the foot frame origin
            com = np.array(ls[0]) - np.array(ls[4])
            v_o = np.array(ls[6]) - np.cross(ls[7], com)  # velocity of the foot frame origin
            pos[k] = np.array(ls[4]) + r
            vel[k] = v_o + np.cross(ls[7], r)
        return pos, vel

    def _pad_forces(self, pos: np.ndarray, vel: np.ndarray) -> np.ndarray:
        f = np.zeros((2, 4, 3))
        d = -pos[..., 2]  # (2, 4) pad compression, m
        touching = d > 0
        fn = np.where(touching, self.K_N * d - self.C_N * vel[..., 2], 0.0).clip(min=0.0)
        new = touching & np.isnan(self.anchor[..., 0])
        self.anchor[new] = pos[new][:, :2]
        self.anchor[~touching] = np.nan
        ft = np.where(touching[..., None],
                      -self.K_T * (pos[..., :2] - np.nan_to_num(self.anchor))
                      - self.C_T * vel[..., :2], 0.0)
        cap = self.MU * fn
        norm = np.linalg.norm(ft, axis=-1)
        slip = norm > cap
        scale = np.where(slip, cap / np.maximum(norm, 1e-12), 1.0)
        ft *= scale[..., None]
        f[..., :2], f[..., 2] = ft, fn
        return f

    def _rigid_forces(self, pos: np.ndarray) -> np.ndarray:
        f = np.zeros((2, 4, 3))
        for c in p.getContactPoints(bodyA=self.body, bodyB=self.plane, physicsClientId=self.cid):
            if c[3] not in self.feet:
                continue
            k = self.feet.index(c[3])
            i = int(np.argmin(np.linalg.norm(pos[k] - np.array(c[5]), axis=1)))
            # force on the robot (body A): normal along n_B plus the two friction forces
            f[k, i] += c[9] * np.array(c[7]) + c[10] * np.array(c[11]) + c[12] * np.array(c[13])
        return f

    def sense(self) -> State:
        cid, b = self.cid, self.body
        pos, quat = p.getBasePositionAndOrientation(b, physicsClientId=cid)
        v, w = p.getBaseVelocity(b, physicsClientId=cid)
        js = p.getJointStates(b, self.rev, physicsClientId=cid)
        cpos, cvel = self._corners()
        self.forces = self._pad_forces(cpos, cvel) if self.contact == "pad" else \
            self._rigid_forces(cpos)
        return State(t=self.t, q=np.array([j[0] for j in js]), dq=np.array([j[1] for j in js]),
                     base_pos=np.array(pos), base_quat=np.array(quat), base_lin_vel=np.array(v),
                     base_ang_vel=np.array(w), sole_forces=self.forces[..., 2].copy(),
                     corner_points=cpos, corner_forces=self.forces.copy())

    def apply(self, tau: np.ndarray) -> None:
        cid, b = self.cid, self.body
        if self.contact == "pad":
            cpos, _ = self._corners()
            for k, link in enumerate(self.feet):
                for i in range(4):
                    if self.forces[k, i, 2] > 0.0:
                        p.applyExternalForce(b, link, self.forces[k, i], cpos[k, i],
                                             p.WORLD_FRAME, physicsClientId=cid)
        p.setJointMotorControlArray(b, self.rev, p.TORQUE_CONTROL, forces=list(tau),
                                    physicsClientId=cid)
        p.stepSimulation(physicsClientId=cid)
        self.t += DT


def run_stand(tmp_path, contact: str, T: float, mass_scale: float = 1.0,
              kp: float = 400.0, seed: int = 0, lag: bool = False,
              per_link: dict[str, float] | None = None,
              observer_tau: float = 0.0, observer_rows: str = "all") -> dict[str, np.ndarray]:
    """Hold ``standing_posture`` from an initial deviation for T s; return the history.

    ``lag=True`` gives the controller the corner forces of the previous step; ``per_link``
    scales the model's masses (and inertias) of the named links (a model error); P1's
    model-error observer runs with ``observer_tau`` (0 = off) on ``observer_rows``.
    """
    params = RobotParams()
    q0 = standing_posture()
    rng = np.random.default_rng(seed)
    dq_init = rng.uniform(-0.03, 0.03, 18)  # rad, initial deviation Δq
    world = World(params, q0 + dq_init, contact, tmp_path)
    model = RobotModel(params.scaled(mass_scale, mass_scale, per_link or {}, per_link or {}))
    kp_, kv_ = gains(np.sqrt(kp), 1.0)
    p1 = ComputedTorque(model, np.full(18, kp_), np.full(18, kv_), observer_tau=observer_tau,
                        dt=DT, observer_rows=observer_rows)
    ref = Reference(q0, np.zeros(18), np.zeros(18))
    err, z, tilt, nsat = [], [], [], 0
    previous = np.zeros((2, 4, 3))
    try:
        for _ in range(int(round(T / DT))):
            s = world.sense()
            if lag:
                previous, s.corner_forces = s.corner_forces, previous
            tau, n = saturate(p1.torques(s, ref), TORQUE_LIMIT)
            p1.applied(tau)
            nsat += n
            world.apply(tau)
            err.append(np.abs(s.q - q0).max())
            z.append(s.base_pos[2])
            R = np.array(p.getMatrixFromQuaternion(s.base_quat)).reshape(3, 3)
            tilt.append(np.arccos(np.clip(R[2, 2], -1, 1)))
    finally:
        world.close()
    return {"err": np.array(err), "z": np.array(z), "tilt": np.array(tilt),
            "nsat": np.array(nsat), "d_hat": p1.d_hat.copy(), "state": s}


def test_gains_pole_placement():
    kp, kv = gains(20.0, 1.0)
    assert (kp, kv) == (400.0, 40.0)
    roots = np.roots([1.0, kv, kp])
    assert np.allclose(roots, -20.0)
    Kp, Kv = joint_gains(GainConfig(arms=PolePlacement(omega_n=10.0, zeta=0.7)))
    assert Kp[URDF_INDEX["left_elbow"]] == 100.0 and Kv[URDF_INDEX["left_elbow"]] == 14.0
    assert Kp[URDF_INDEX["right_knee"]] == 400.0
    with pytest.raises(KeyError):
        per_group({"legs": 1.0})
    with pytest.raises(ValueError):
        gains(-1.0, 1.0)


def test_saturate_counts():
    tau, n = saturate(np.array([1.0, -5.0, 3.0]), np.array([2.0, 2.0, 4.0]))
    assert n == 1 and np.allclose(tau, [1.0, -2.0, 3.0])


@pytest.mark.parametrize("mass_scale", [1.0, 1.1])
def test_p1_holds_posture_on_compliant_pad(tmp_path, mass_scale):
    """Joint errors from Δq = ±0.03 rad converge below 1e-3 rad within 1.5 s; no fall;
    also with the model's masses and inertias 10 % too large."""
    h = run_stand(tmp_path, "pad", T=1.5, mass_scale=mass_scale)
    assert h["err"][0] > 0.01  # there was a deviation to correct
    assert h["err"][-200:].max() < 1e-3, h["err"][-1]
    assert h["tilt"].max() < 0.1  # rad: did not fall
    assert h["z"].min() > h["z"][0] - 0.05


def test_model_error_observer_finds_the_missing_generalized_force(tmp_path):
    """The observer's residual is ≈ 0 with the model the plant is; with a trunk 20 % heavy in
    the model it finds the trunk's extra weight on the base's vertical row (ĥ_true − ĥ_model:
    the other rows also carry (Ĥ_true − Ĥ_model) v̇ of this world's slow sway) and nothing on
    the leg joints (the trunk is in no leg joint's subtree from the pelvis); and it takes the
    steady joint error the wrong trunk leaves."""
    trunk = {"lower_trunk": 1.2, "upper_trunk": 1.2}
    exact = run_stand(tmp_path, "pad", T=1.0, observer_tau=0.05)
    assert np.abs(exact["d_hat"]).max() < 0.05, np.abs(exact["d_hat"]).max()  # N, N·m
    off = run_stand(tmp_path, "pad", T=1.5, per_link=trunk)
    on = run_stand(tmp_path, "pad", T=1.5, per_link=trunk, observer_tau=0.05)
    params = RobotParams()
    truth, wrong = RobotModel(params), RobotModel(params.scaled(1.0, 1.0, trunk, trunk))
    truth.update(on["state"])
    wrong.update(on["state"])
    dh = truth.h - wrong.h  # N (base rows 0–2), N·m
    assert abs(dh[2]) > 50.0  # the trunk's extra weight on the base's vertical row
    np.testing.assert_allclose(on["d_hat"][2], dh[2], rtol=0.01)
    assert np.abs(on["d_hat"][6:18]).max() < 0.01  # N·m, the 12 leg joints
    assert off["err"][-200:].max() > 5e-3  # the wrong trunk leaves a steady joint error...
    assert on["err"][-200:].max() < 0.2 * off["err"][-200:].max()  # ...the observer takes it
    with pytest.raises(ValueError):
        ComputedTorque(truth, np.ones(18), np.ones(18), observer_tau=-1.0)


def test_the_weight_observer_takes_the_missing_weight_and_not_a_push(tmp_path):
    """``observer_rows="weight"``: only the base's vertical row is observed. With the trunk
    20 % heavy in the model it finds the same vertical force as the full observer (the extra
    weight) and nothing elsewhere; a push on the trunk — a horizontal force and its moments,
    the residual of a 200 N push — leaves it at 0, where the full observer takes it in."""
    from bipedrl.control.tracking import BASE_VERTICAL, _observe

    trunk = {"lower_trunk": 1.2, "upper_trunk": 1.2}
    full = run_stand(tmp_path, "pad", T=1.5, per_link=trunk, observer_tau=0.05)
    w = run_stand(tmp_path, "pad", T=1.5, per_link=trunk, observer_tau=0.05,
                  observer_rows="weight")
    np.testing.assert_allclose(w["d_hat"][BASE_VERTICAL], full["d_hat"][BASE_VERTICAL],
                               rtol=0.02)
    assert abs(w["d_hat"][BASE_VERTICAL]) > 50.0  # N, the trunk's extra weight
    others = np.delete(w["d_hat"], BASE_VERTICAL)
    assert np.all(others == 0.0)
    off = run_stand(tmp_path, "pad", T=1.5, per_link=trunk)
    # the steady joint error the wrong trunk leaves (14.6 mrad), taken (1.2; the full 1.0)
    assert w["err"][-200:].max() < 0.15 * off["err"][-200:].max()
    n, alpha, dt = 24, 0.05, 1e-3
    M, v, tau = np.eye(n), np.zeros(n), np.zeros(18)
    push = np.zeros(n)
    push[[0, 4, 18]] = 200.0, 60.0, 60.0  # N along x; N·m about y on the base and the waist
    rows = np.zeros(n, dtype=bool)
    rows[BASE_VERTICAL] = True
    d_w, d_all = np.zeros(n), np.zeros(n)
    for _ in range(50):  # 50 ms
        _observe(M, push, tau, v, v, dt, alpha, rows, d_w)
        _observe(M, push, tau, v, v, dt, alpha, np.ones(n, dtype=bool), d_all)
    assert np.all(d_w == 0.0) and d_all[0] > 150.0
    with pytest.raises(ValueError, match="observer_rows"):
        ComputedTorque(RobotModel(RobotParams()), np.ones(18), np.ones(18), observer_rows="z")


def test_swing_leg_takes_its_own_poles_while_unloaded():
    """``swing_omega_n``: the leg whose sole carries < ``swing_force`` tracks with the swing
    poles (its q̈_cmd answers an error with k_p = ω², k_v = 2ζω), the loaded leg and the upper
    body keep theirs; with both feet loaded nothing changes."""
    from bipedrl.control.gains import swing_gains

    model = RobotModel(RobotParams())
    Kp, Kv = joint_gains()
    p1 = ComputedTorque(model, Kp, Kv, swing=swing_gains(GainConfig(swing_omega_n=25.0)))
    q0 = standing_posture()
    s = _empty_state(q0 + 0.01)  # every joint 10 mrad off
    s.sole_forces[0] = 200.0  # left loaded, right in the air
    ref = Reference(q0, np.zeros(18), np.zeros(18))
    p1.torques(s, ref)
    np.testing.assert_allclose(p1.qdd_cmd[6:12], -625.0 * 0.01)  # right leg: 25²
    np.testing.assert_allclose(p1.qdd_cmd[:6], -400.0 * 0.01)  # left leg: 20²
    np.testing.assert_allclose(p1.qdd_cmd[12:], -400.0 * 0.01)
    assert p1.kv[6] == 50.0 and p1.kv[0] == 40.0
    s.sole_forces[1] = 200.0  # both loaded: the configured poles again
    p1.torques(s, ref)
    np.testing.assert_allclose(p1.qdd_cmd, -400.0 * 0.01)
    assert swing_gains(GainConfig()) is None  # 0 = the legs' poles


def test_p1_stands_on_rigid_contact(tmp_path):
    """PyBullet's rigid contact with last step's forces: stands for 1 s, errors bounded
    (it does not converge and falls later, see the module docstring)."""
    h = run_stand(tmp_path, "rigid", T=1.0)
    assert h["tilt"].max() < 0.1
    assert h["z"].min() > h["z"][0] - 0.05
    assert h["err"].max() < 0.1


def test_forces_one_step_old_do_not_converge_on_pad(tmp_path):
    """The design decision of tracking.py: the same law fed last step's forces does not
    converge on the pad (seen: errors ~1e-2 rad, a fall at about 2.5 s)."""
    h = run_stand(tmp_path, "pad", T=1.0, lag=True)
    assert h["err"][-200:].max() > 1e-3
