"""The reduced balance plant of issue 6: a foot on the elastic pad carrying an inverted pendulum.

    ground (inclined, R_gw) ─ pad (4 corners = sensors F1..F4) ─ foot (Table 1, 1.15 kg, free)
        ─ ankle roll (x) ─ ankle link (Table 1, 1.53 kg, 0.1 m) ─ ankle pitch (y)
        ─ pendulum (ToyConfig: m, h, I)

The ankle is the biped's (:mod:`bipedrl.robot.urdf`): the roll axis passes through the foot
frame origin, ``ankle_height`` (0.06 m) above the sole, the pitch axis one ankle-link length
(0.1 m) higher. This matters: a foot pitching about an axis at its own height (0.009 kg·m²)
chatters on the pad at dt = 1 ms (measured: heel and toe alternately unloaded within 20 ms);
foot + ankle link pitching about the upper axis (≈ 0.036 kg·m²) is the case the pad was designed
for. The sole corners are ``RobotParams().sole_sensor_positions()`` shifted down to the sole.
The pendulum's COM is ``com_height`` above the pitch axis.
Joint torques τ (2,) = (roll, pitch), URDF convention: +τ acts on the child (the pendulum
side) about the joint axis, −τ on the foot.

PyBullet settings as in :mod:`bipedrl.sim.biped` (inertia from the file, zero damping, motors
off, torques sent every step, the pad's corner forces by ``applyExternalForce`` in the world
frame, the foot–ground collision filtered out). This module lives in ``bipedrl/sim`` (the
only package that imports PyBullet); PyBullet is imported lazily inside :class:`ToyPlant`.

Posture holder (the "tracking" of this plant, :func:`bipedrl.control.pd.posture_pd`): τ = −K_p q
− K_d q̇ about the flat-ground posture q0 = 0 (pendulum upright in the foot frame). On a slope
the foot lies on the incline, so that posture tilts the pendulum downhill and leaves a ZMP
offset of about h·γ·K_p/(K_p − m g h) that only a compensator torque can remove.
"""

from __future__ import annotations

import math
import tempfile
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bipedrl.robot.frames import ground_rotation, matrix_to_quat, quat_to_matrix
from bipedrl.robot.frames import rot_x as _rot_x
from bipedrl.robot.frames import rot_y as _rot_y
from bipedrl.robot.params import RobotParams
from bipedrl.sim.base import TerrainConfig
from bipedrl.sim.bullet import GRAVITY, apply_corner_forces, new_world
from bipedrl.sim.footpad import ContactConfig, Pad

G = GRAVITY  # m/s²
ANKLE_LINK = "ankle"  # the Table 1 ankle link between the roll and the pitch joint


@dataclass
class ToyConfig:
    """The reduced balance plant of issue 6: one foot on the footpad carrying an inverted
    pendulum (the upper body of Table 1) on a 2-DOF ankle (roll, pitch)."""

    mass: float = 50.06
    """Pendulum mass: lower + upper trunk, head and arms of Table 1, kg."""
    com_height: float = 0.6
    """Height of the pendulum's centre of mass above the ankle axes, m."""
    inertia: list[float] = field(default_factory=lambda: [3.0, 3.0, 0.4])
    """Pendulum inertia about its COM (I_x, I_y, I_z), kg·m²."""
    kp: float = 2000.0
    """Ankle PD stiffness that holds the flat-ground posture, N·m/rad."""
    kd: float = 5.0
    """Ankle PD damping, N·m·s/rad (bounded by the light foot, see PDConfig.kd_ankle)."""
    kd_trunk: float = 200.0
    """N·m·s/rad: the velocity gain of the tracking PD applied to the joint rates estimated from
    the trunk gyro (ToySense.dq_gyro). The posture PD's reference is q0 = 0, q̇0 = 0, so
    −K_d,trunk·q̇ is its own velocity term, not balance feedback (no ZMP or force enters it); it
    only uses a cleaner measurement of q̇ than the joint encoder, whose rate carries the foot's
    rocking on the pad and caps the encoder gain at ≈ 12 N·m·s/rad at 1 ms. 200 gives the
    pendulum mode (K_p − m g h ≈ 1650 N·m/rad on ≈ 28 kg·m², 1.2 Hz) a damping ratio ≈ 0.45
    instead of ≈ 0.03 (measured settling: see the issue 6 note)."""
    p_dr_filter: float = 0.1
    """s: time constant of a first-order low-pass between the compensator's commanded P_dr
    (GARIC's SAM output or the PI's) and the ankle. A step of P_dr first pushes the foot (ZMP
    the wrong way, within ≈ 25 ms) and only then leans the body (the held response); the lag
    keeps the wrong-way spike of a SAM sample small enough not to lift a sole edge, and is the
    same for every compensator. 0 = no filter."""
    start: str = "balance"
    """The pose every episode starts from (at rest):
    ``balance`` = the posture PD's static balance on the slope (the ZMP error of tracking alone
    is then constant); ``upright`` = the pendulum along the world vertical, which the flat-
    ground PD snaps back with a ≈ kp·slope ≈ 100 N·m step (measured: ZMP error 60 mm within 0.1
    s, overshoot to 100 mm; the toy falls sideways at a 2° lateral slope), so it is not the
    default."""

    def validate(self) -> None:
        if self.start not in ("balance", "upright"):
            raise ValueError(f"ToyConfig.start={self.start!r} is not valid; choose one of: "
                             "balance, upright")


@dataclass
class ToySense:
    """What the toy's sensors give (the compensator's whole view of the plant)."""

    t: float
    """Simulated time, s."""
    q: np.ndarray
    """(2,) ankle roll, pitch angles, rad (0 = pendulum upright in the foot frame)."""
    dq: np.ndarray
    """(2,) ankle joint velocities, rad/s."""
    sole_forces: np.ndarray
    """(4,) normal forces of the sensors F1..F4, N."""
    corner_points: np.ndarray
    """(4, 3) world positions of the sole corners (sensor points), m."""
    foot_pos: np.ndarray
    """(3,) world position of the foot frame (on the ankle axes), m."""
    foot_rot: np.ndarray
    """(3, 3) foot frame → world rotation."""
    dq_gyro: np.ndarray
    """(2,) joint rates estimated from the trunk (pendulum) gyro with the foot taken as still on
    the ground: ω_p in the ground frame projected on the roll axis e_x and the pitch axis
    Rx(q1)·e_y, rad/s. Equal to dq to within the foot's pad rocking (the foot's rotation on the
    pad, a few mrad at tens of Hz, is what makes the raw dq unusable for a large K_d)."""


def toy_urdf(toy: ToyConfig, params: RobotParams) -> str:
    """URDF text of the toy: foot (base) → roll → ankle link → pitch → pendulum."""
    foot, ankle = params.links["foot"], params.links["ankle"]
    g = params.geometry
    fx = (g.l2 - g.l1) / 2
    fi = foot.inertia
    pi = toy.inertia

    def inertial(m: float, xyz: tuple[float, float, float], I: tuple | list) -> str:
        return (f'<inertial><origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}"/>'
                f'<mass value="{m:.6g}"/><inertia ixx="{I[0]:.6g}" iyy="{I[1]:.6g}" '
                f'izz="{I[2]:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')

    def joint(name: str, parent: str, child: str, axis: str, z: float) -> str:
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="0 0 {z:.6g}"/><axis xyz="{axis}"/>'
                '<limit lower="-1.2" upper="1.2" effort="1000" velocity="30"/>'
                '<dynamics damping="0" friction="0"/></joint>')

    h = toy.com_height
    box = (f'<visual><origin xyz="{fx:.6g} 0 {-g.ankle_height / 2:.6g}"/><geometry>'
           f'<box size="{g.l1 + g.l2:.6g} {g.l3:.6g} {0.6 * g.ankle_height:.6g}"/>'
           '</geometry></visual>')
    col = (f'<collision><origin xyz="{fx:.6g} 0 {-g.ankle_height / 2:.6g}"/><geometry>'
           f'<box size="{g.l1 + g.l2:.6g} {g.l3:.6g} {0.6 * g.ankle_height:.6g}"/>'
           '</geometry></collision>')
    body = (f'<visual><origin xyz="0 0 {h:.6g}"/><geometry><cylinder radius="0.12" '
            f'length="{1.2 * h:.6g}"/></geometry></visual>'
            f'<collision><origin xyz="0 0 {h:.6g}"/><geometry><cylinder radius="0.12" '
            f'length="{1.2 * h:.6g}"/></geometry></collision>')
    return "".join([
        '<?xml version="1.0"?><robot name="bipedrl_toy">',
        f'<link name="foot">{inertial(foot.mass, (fx, 0.0, -g.ankle_height / 2), fi)}'
        f'{box}{col}</link>',
        joint("ankle_roll", "foot", ANKLE_LINK, "1 0 0", 0.0),
        f'<link name="{ANKLE_LINK}">'
        f'{inertial(ankle.mass, (0, 0, ankle.length / 2), ankle.inertia)}</link>',
        joint("ankle_pitch", ANKLE_LINK, "pendulum", "0 1 0", ankle.length),
        f'<link name="pendulum">{inertial(toy.mass, (0.0, 0.0, h), pi)}{body}</link>',
        "</robot>",
    ])


def equilibrium_posture(toy: ToyConfig, R_gw: np.ndarray, params: RobotParams,
                        tau_extra: np.ndarray | None = None, iters: int = 60) -> np.ndarray:
    """(2,) static q of the pendulum under the posture PD (+ a constant joint τ) with the foot
    flat on ground R_gw: the fixed point of K_p q = τ_gravity(q) + τ_extra, rad."""
    tau_extra = np.zeros(2) if tau_extra is None else np.asarray(tau_extra, float)
    ankle = params.links["ankle"]
    g_f = R_gw.T @ np.array([0.0, 0.0, -G])  # (3,) gravity acceleration in the foot frame
    q = np.zeros(2)
    for _ in range(iters):
        Rx = _rot_x(q[0])
        P = Rx @ np.array([0.0, 0.0, ankle.length])  # pitch axis point, foot frame
        c_p = P + Rx @ _rot_y(q[1]) @ np.array([0.0, 0.0, toy.com_height])  # pendulum COM
        m_p = np.cross(c_p - P, toy.mass * g_f)  # about the pitch point
        m_r = np.cross(c_p, toy.mass * g_f) + np.cross(P / 2, ankle.mass * g_f)  # about origin
        tau_g = np.array([m_r[0], (Rx.T @ m_p)[1]])
        q = (tau_g + tau_extra) / toy.kp
    return q


def upright_posture(R_gw: np.ndarray) -> np.ndarray:
    """(2,) q that puts the pendulum axis (ankle → COM) along the world vertical with the foot
    flat on ground R_gw: Rx(q1)·Ry(q2)·e_z = R_gwᵀ·e_z, rad (q = 0 on flat ground)."""
    d = R_gw.T @ np.array([0.0, 0.0, 1.0])  # (3,) world vertical in the foot frame
    return np.array([math.atan2(-d[1], d[2]), math.asin(max(-1.0, min(1.0, d[0])))])


class ToyPlant:
    """PyBullet toy balance plant: ``reset()``, ``sense()``, ``apply(tau)``, ``step()``,
    ``close()``."""

    def __init__(self, toy: ToyConfig, contact: ContactConfig, terrain: TerrainConfig,
                 dt: float, params: RobotParams | None = None):
        import pybullet as pb  # lazily: the simulator stays behind this class

        self.pb = pb
        self.toy = toy
        self.params = params or RobotParams()
        self.dt = dt
        self.R_gw = ground_rotation(terrain.slope_x_deg, terrain.slope_y_deg)
        self.cid, (self.ground,) = new_world(pb, dt, self.R_gw)
        c = self.cid
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "toy.urdf"
            path.write_text(toy_urdf(toy, self.params))
            self.body = pb.loadURDF(str(path), [0, 0, 1.0], flags=pb.URDF_USE_INERTIA_FROM_FILE,
                                    physicsClientId=c)
        self.joint_ids = [0, 1]  # ankle_roll, ankle_pitch
        for link in (-1, 0, 1):
            pb.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0, restitution=0.0, physicsClientId=c)
        pb.setJointMotorControlArray(self.body, self.joint_ids, pb.VELOCITY_CONTROL,
                                     forces=[0.0, 0.0], physicsClientId=c)
        pb.setCollisionFilterPair(self.body, self.ground, -1, -1, 0, physicsClientId=c)
        self.link_names = ["foot", ANKLE_LINK, "pendulum"]
        self.mass = sum(pb.getDynamicsInfo(self.body, i, physicsClientId=c)[0]
                        for i in (-1, 0, 1))  # kg: foot + ankle link + pendulum
        self.corners_foot = self.params.sole_sensor_positions() + np.array(
            [0.0, 0.0, -self.params.geometry.ankle_height])  # (4, 3) foot frame
        self.pad = Pad(contact, dt)
        self.sink = self.pad.static_deflection(self.mass * G, 4)
        self._tau = np.zeros(2)
        self._f = np.zeros((4, 3))
        self._fn = np.zeros(4)
        self.t = 0.0
        self._k = 0

    def reset(self, q: np.ndarray | None = None) -> None:
        """Foot flat on the incline at the world origin, sunk by the static pad deflection;
        pendulum at ``q`` (default: the static equilibrium of the posture PD on this slope),
        everything at rest."""
        pb, c = self.pb, self.cid
        if q is None:
            q = equilibrium_posture(self.toy, self.R_gw, self.params)
        q = np.asarray(q, float)
        R_fg = self.static_tilt(q)  # foot → ground: the small tilt of the loaded pad
        h = self.params.geometry.ankle_height
        R_fw = self.R_gw @ R_fg
        # PyBullet's base frame is the foot's inertial (COM) frame
        pos = (self.R_gw @ np.array([0.0, 0.0, h - self._static_sink])
               + R_fw @ self._foot_com_local())
        pb.resetBasePositionAndOrientation(self.body, pos.tolist(),
                                           matrix_to_quat(R_fw).tolist(), physicsClientId=c)
        pb.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=c)
        for j, qi in zip(self.joint_ids, q, strict=True):
            pb.resetJointState(self.body, j, float(qi), 0.0, physicsClientId=c)
        self.pad.reset()
        self.t, self._k = 0.0, 0
        self._tau = np.zeros(2)
        p, v = self._corners()
        self._f, self._fn = self._pad(p, v)

    def static_forces(self, q: np.ndarray) -> np.ndarray:
        """(4,) static sensor forces F1..F4 with the pendulum at rest at ``q`` on this ground, N:
        the whole weight's normal component acting at the projection of the COM along gravity
        onto the sole plane, shared by the four pad springs under a rigid sole."""
        from bipedrl.balance.zmp import corner_forces_from_wrench

        c_f = self._com_foot_frame(q) - np.array([0.0, 0.0, -self.params.geometry.ankle_height])
        d = self.R_gw.T @ np.array([0.0, 0.0, -1.0])  # gravity direction, foot(=ground) frame
        cop = c_f - (c_f[2] / d[2]) * d  # on the sole plane z = 0 (sole frame)
        Fn = self.mass * G * float(self.R_gw[2, 2])
        with warnings.catch_warnings():  # a lifted corner is expected on a slope
            warnings.simplefilter("ignore", RuntimeWarning)
            return corner_forces_from_wrench(Fn, Fn * cop[1], -Fn * cop[0],
                                             self.params.sole_sensor_positions())

    def _com_foot_frame(self, q: np.ndarray) -> np.ndarray:
        """(3,) whole COM in the foot frame (origin on the roll axis) at joint angles q."""
        ankle = self.params.links["ankle"]
        Rx = _rot_x(float(q[0]))
        P = Rx @ np.array([0.0, 0.0, ankle.length])
        c_p = P + Rx @ _rot_y(float(q[1])) @ np.array([0.0, 0.0, self.toy.com_height])
        m_f = self.params.links["foot"].mass
        acc = m_f * self._foot_com_local() + ankle.mass * P / 2 + self.toy.mass * c_p
        return acc / self.mass

    def static_tilt(self, q: np.ndarray) -> np.ndarray:
        """(3, 3) foot → ground rotation of the statically loaded pad (sets ``_static_sink``):
        each corner's deflection inverts the stiffening spring F = kδ/(1 − δ/t), and a plane
        δ = δ0 + θ_x y − θ_y x is fitted through them."""
        pp = self.pad.params
        F = self.static_forces(q)
        delta = F * pp.thickness / (pp.k * pp.thickness + F)  # (4,) m
        xy = self.params.sole_sensor_positions()[:, :2]
        on = F > 0.0  # a lifted corner does not constrain the plane
        A = np.column_stack([np.ones(4), xy[:, 1], -xy[:, 0]])[on]
        d0, tx, ty = np.linalg.lstsq(A, delta[on], rcond=None)[0]
        # rotating the foot by Rx(a)·Ry(b) raises a corner by a·y − b·x, so the corners sink
        # by δ0 + θ_x y − θ_y x for a = −θ_x, b = −θ_y
        self._static_sink = float(d0)
        return _rot_x(-tx) @ _rot_y(-ty)

    def _corners(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions and velocities (4, 3) of the sole corners."""
        pb, c = self.pb, self.cid
        pos, quat = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(self.body, physicsClientId=c)
        R = quat_to_matrix(np.array(quat))
        p = np.array(pos) + (self.corners_foot - self._foot_com_local()) @ R.T
        # PyBullet's base position is the foot's COM (inertial origin)
        v = np.array(lin) + np.cross(np.array(ang), p - np.array(pos))
        return p, v

    def _pad(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        f, fn = self.pad.forces(np.stack([p, p + 10.0 * self.R_gw[:, 2]]),
                                np.stack([v, v]), self.R_gw)  # second "foot" far above: no force
        return f[0], fn[0]

    def foot_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(3,) world position of the foot frame (on the ankle axes) and (3, 3) its rotation."""
        pos, quat = self.pb.getBasePositionAndOrientation(self.body, physicsClientId=self.cid)
        R = quat_to_matrix(np.array(quat))
        return np.array(pos) - R @ self._foot_com_local(), R

    def _foot_com_local(self) -> np.ndarray:
        g = self.params.geometry
        return np.array([(g.l2 - g.l1) / 2, 0.0, -g.ankle_height / 2])

    def sense(self) -> ToySense:
        """Joint angles and velocities, the four sole forces and the corner points."""
        pb, c = self.pb, self.cid
        js = pb.getJointStates(self.body, self.joint_ids, physicsClientId=c)
        p, _ = self._corners()
        pos, R = self.foot_pose()
        q = np.array([s[0] for s in js])
        w = pb.getLinkState(self.body, 1, computeLinkVelocity=1, physicsClientId=c)[7]
        w_g = self.R_gw.T @ np.array(w)  # (3,) pendulum angular velocity, ground frame
        dq_gyro = np.array([w_g[0], w_g[1] * math.cos(q[0]) + w_g[2] * math.sin(q[0])])
        return ToySense(t=self.t, q=q, dq=np.array([s[1] for s in js]),
                        sole_forces=self._fn.copy(), corner_points=p, foot_pos=pos, foot_rot=R,
                        dq_gyro=dq_gyro)

    def apply(self, tau: np.ndarray) -> None:
        """Ankle torques (2,) = (roll, pitch), N·m, held for the next step."""
        self._tau = np.asarray(tau, float)

    def step(self) -> None:
        """Advance one period dt: torques, pad forces at the corners, one PyBullet step."""
        pb, c = self.pb, self.cid
        pb.setJointMotorControlArray(self.body, self.joint_ids, pb.TORQUE_CONTROL,
                                     forces=self._tau.tolist(), physicsClientId=c)
        p, v = self._corners()
        f, fn = self._pad(p, v)
        on = (fn > 0.0) | f.any(axis=1)  # (4,) a pushing or sliding corner
        apply_corner_forces(pb, c, self.body, [-1], f[None], p[None], on[None])
        self._f, self._fn = f, fn
        pb.stepSimulation(physicsClientId=c)
        self._k += 1
        self.t = self._k * self.dt

    def com(self) -> np.ndarray:
        """(3,) centre of mass of the toy, world, m."""
        pb, c = self.pb, self.cid
        pos, _ = pb.getBasePositionAndOrientation(self.body, physicsClientId=c)
        ls = pb.getLinkStates(self.body, [0, 1], computeForwardKinematics=1, physicsClientId=c)
        m = [pb.getDynamicsInfo(self.body, i, physicsClientId=c)[0] for i in (-1, 0, 1)]
        acc = m[0] * np.array(pos) + m[1] * np.array(ls[0][0]) + m[2] * np.array(ls[1][0])
        return acc / self.mass

    def link_frames(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Names, positions (3, 3) and quaternions (3, 4) of the link frames, world."""
        pb, c = self.pb, self.cid
        pos, R = self.foot_pose()
        ls = pb.getLinkStates(self.body, [0, 1], computeForwardKinematics=1, physicsClientId=c)
        P = np.array([pos] + [s[4] for s in ls])
        Q = np.array([matrix_to_quat(R)] + [s[5] for s in ls])
        return self.link_names, P, Q

    def close(self) -> None:
        if self.pb.isConnected(self.cid):
            self.pb.disconnect(self.cid)
