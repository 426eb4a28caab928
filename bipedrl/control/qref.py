"""Sect. 4.4: q_ref by whole-body COG balancing (Sugihara & Nakamura), the slow part of Fig. 4.

P2's fast ankle/hip/waist torques put the ZMP where the nominal ZMP 0_zmp is, but they fight
joint tracking (P1 pulls back to q0): the compensated body tilts, the swing foot never lands on
the slope, or strikes the ground in mid-swing on flat ground. The paper replaces q0 in eq. 3 by
q_ref, computed in real time so that the motion keeps its contacts and the COG compensates the
deviation of the real posture. Here q_ref is a *virtual robot* integrated by differential
inverse kinematics on the controller's Pinocchio model, each control step:

    v* = argmin_v  Σ_t w_t ‖J_t v − ẋ_t‖² + w_p ‖v_j − q̇_p‖² + μ ‖v‖²,
    q_v ← q_v ⊕ v* dt,     q_ref = joints of q_v,  q̇_ref = v*_j,  q̈_ref = d/dt q̇_ref (filtered)

with the tasks t (all world-aligned; ẋ_t = feed-forward + K_t · error):

* contact feet (6-D, at the sole origin): every foot in contact holds the pose where it landed
  (latched at the measured touch-down, drifting slowly towards the measured pose), so q_ref
  never asks the body for a posture its feet cannot reach;
* swing foot (6-D): its planned path relative to the nominal support sole, placed in the
  *measured ground frame* under the support foot (a plane fitted to the support corners pushed
  back out of the pad by their measured deflection δ = F/(k + F/t)), so on an unknown slope it
  lands flat on the slope; the offset it has at lift-off fades out over the swing; a foot that
  has not felt the ground at the end of its nominal swing keeps descending along the ground
  normal at ``descent_speed``; one that lands early stops (it becomes a contact foot);
* centre of mass (x, y): a COG–ZMP regulator on the linear inverted pendulum
  (ω = √(g/z_c)): a reference COM c_r integrated as c̈_r = ω² (c_r − p_d) with the desired ZMP
  p_d = 0_zmp + k_ξ (ξ_r − ξ_0) (ξ = c + ċ/ω the divergent component of motion, ξ_0 the
  nominal one) clipped ``zmp_margin`` inside the soles in contact, pulled towards the measured
  COM with ``tau_com``. With k_ξ → 0 the reference moves as the real COM does while P2 holds
  the ZMP at 0_zmp (every millimetre the regulator moves the ZMP is ZMP error by the paper's
  measure), k_ξ > 1 brings the DCM back to the plan;
* trunk (pelvis) orientation (3-D): upright in the world (gravity), yaw as planned;
* posture: towards the nominal joint angles q0, with what is left.

Conventions (Pinocchio): the free-flyer velocity is in the LOCAL base frame, so the pelvis's
world angular velocity is R ω_loc (Jacobian [0 R 0]); a sole point's linear Jacobian is
J_lin − [r]× J_ang with r = R s (foot origin to sole origin, world axes).

Phase logic from the sensors (debounced touch-down by force threshold), not from the clock.
The controller sees only :class:`~bipedrl.state.State` and its own model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from bipedrl.balance.polygon import support_polygon
from bipedrl.balance.support import DebouncedContact
from bipedrl.jit import kernel
from bipedrl.model.dynamics import N_BASE, NV, RobotModel
from bipedrl.model.linalg import cholesky_solve
from bipedrl.robot.urdf import foot_sole_offset
from bipedrl.state import Reference, State


@dataclass
class SensedContactConfig:
    """What both q_ref generators (:class:`QRefConfig`, and the footholds q_ref's
    :class:`~bipedrl.control.stabilizer.StabilizerConfig`) assume of the feet and the body:
    the debounced contact thresholds, the controller's pad estimate, the LIPM height and the
    late foot's descent. Units SI."""

    com_height: float = 1.07
    """z_c of the linear inverted pendulum (ω = √(g/z_c)), m."""
    touchdown_force: float = 50.0
    """Sole-normal force above which a foot is taken as landed, N."""
    liftoff_force: float = 20.0
    """Sole-normal force below which a foot is taken as lifted, N."""
    debounce: int = 3
    """Control steps a force must stay beyond its threshold to change the contact, 1."""
    descent_speed: float = 0.1
    """A swing foot still in the air after its nominal swing descends along the ground normal
    at this speed, m/s."""
    pad_k: float = 1.25e5
    """The controller's estimate of the pad's vertical spring per corner, N/m."""
    pad_thickness: float = 0.02
    """The controller's estimate of the pad thickness, m."""

    def __post_init__(self) -> None:
        name = type(self).__name__
        for key in ("com_height", "pad_k", "pad_thickness"):
            if not getattr(self, key) > 0:
                raise ValueError(f"{name}.{key} must be > 0, got {getattr(self, key)}")
        if not self.liftoff_force < self.touchdown_force:
            raise ValueError(f"{name}.liftoff_force must be < touchdown_force")
        if self.debounce < 1:
            raise ValueError(f"{name}.debounce must be >= 1")


@dataclass
class QRefConfig(SensedContactConfig):
    """Settings of the q_ref generator (Sect. 4.4). Units SI."""

    mode: str = "virtual"
    """``virtual``: q_ref is a virtual robot integrated by the IK (q_v ← q_v ⊕ v dt);
    ``measured``: the tasks are evaluated at the measured configuration and
    q_ref = q ⊕ Δq with Δq the weighted least-squares step that closes every task error,
    q̇_ref from the tasks' feed-forward velocities."""
    solve_every: int = 5
    """The IK is solved every this many control steps; in between q_ref moves on with q̇_ref
    (a touch-down or lift-off forces a solve), 1."""
    k_foot: float = 200.0
    """Gain of the foot pose tasks (contact and swing), s⁻¹."""
    k_swing: float = 20.0
    """Gain of the swing foot task on the error of the MEASURED swing sole, s⁻¹ (integral
    action through the virtual robot)."""
    tau_offset: float = 0.01
    """Low-pass time constant of the measured swing sole pose, s."""
    k_com: float = 50.0
    """Gain of the COM task towards the regulator's reference COM, s⁻¹."""
    w_height: float = 10.0
    """Weight of the COM height task, 1."""
    tau_height: float = 0.1
    """Time constant with which the COM height target approaches the nominal height above the
    estimated ground, s."""
    k_trunk: float = 50.0
    """Gain of the trunk orientation task, s⁻¹."""
    k_posture: float = 5.0
    """Gain of the posture task towards q0, s⁻¹."""
    w_contact: float = 100.0
    """Weight of a contact foot task (per row; m⁻² and rad⁻² alike), 1."""
    w_swing: float = 30.0
    """Weight of the swing foot task, 1."""
    w_com: float = 10.0
    """Weight of the COM task, 1."""
    w_trunk: float = 3.0
    """Weight of the trunk orientation task, 1."""
    trunk_measured: bool = False
    """The trunk task closes on the measured pelvis orientation (integral action through the
    virtual robot, gain ``k_trunk_measured``) instead of the virtual one."""
    k_trunk_measured: float = 5.0
    """Gain of the trunk task on the measured pelvis, s⁻¹."""
    tau_trunk: float = 0.1
    """After a touch-down re-synchronises the virtual robot, its trunk target returns from the
    measured orientation to upright with this time constant, s."""
    w_upper: float = 0.0
    """Weight of the upper trunk's orientation task (upright in the world too), 1 (0 = off)."""
    w_posture: float = 0.01
    """Weight of the posture task (per joint), 1."""
    damping: float = 1e-6
    """μ, Levenberg–Marquardt damping of the least-squares solve, 1."""
    k_dcm: float = 0.0
    """k_ξ: DCM feedback gain of the desired ZMP p_d = 0_zmp + k_ξ (ξ_r − ξ_0), 1."""
    k_dcm_double: float = 2.0
    """k_ξ while both feet are in contact, 1 (the weight transfer: the DCM must come back over
    the new support before the next step)."""
    admittance: float = 3e-5
    """A of the foot force difference control in double support, m/(N·s) (0 = off)."""
    tau_dz_filter: float = 0.0
    """Low-pass time constant of the force-difference error, s (0 = none)."""
    tau_dz: float = 0.5
    """Leak time constant of the foot height difference dz, s."""
    dz_max: float = 0.02
    """Bound on dz, m."""
    p2_off: list[float] = field(default_factory=lambda: [2.0, 3.0])
    """P2 fades out between these fractions of the swing (past 1: not before the touch-down), 1."""
    p2_in_double: bool = False
    """P2 keeps acting (on the more loaded foot) through double support, 1."""
    com_task_single: bool = True
    """COM (x, y) task in single support too; ``False``: in single support the COM is left to
    P2, which puts the ZMP at p_d of the measured DCM (the IK keeps trunk, feet, height and
    posture), and the kinematic COM task acts in double support only."""
    com_acc_max: float = 0.0
    """Bound on the reference COM's horizontal acceleration, m/s² (0 = none)."""
    resync: str = "full"
    """At a touch-down the virtual robot is re-synchronised to the measured configuration
    (``full``) or only moved rigidly onto the measured support sole (``base``)."""
    zmp_to_p2: bool = True
    """P2 regulates the ZMP to the regulator's desired ZMP p_d instead of 0_zmp (the two are
    equal for k_ξ = 0 away from the sole edges)."""
    zmp_margin: float = 0.02
    """The desired ZMP is clipped this far inside the soles in contact, m."""
    tau_com: float = 0.2
    """Time constant with which the reference COM is pulled to the measured one, s."""
    hold_tau: float = 2.0
    """Time constant with which a contact foot's held pose follows its measured pose, s."""
    hold_tau_double: float = 2.0
    """Time constant of the held orientation of the feet in double support, s."""
    landing_offset: float = 0.0
    """The swing path ends this far above the estimated ground (growing linearly over the
    swing): the ground lower than planned by as much (tests of a late landing), m."""
    fade: float = 0.7
    """Fraction of the swing over which the lift-off offset of the swing foot fades out, 1."""
    tau_ground: float = 0.02
    """Low-pass time constant of the ground-plane estimate, s."""
    qdd_filter: float = 0.01
    """Low-pass time constant of q̈_ref = d/dt q̇_ref, s."""

    def __post_init__(self) -> None:
        super().__post_init__()  # com_height, pad estimate, contact thresholds, debounce
        for key in ("k_foot", "k_swing", "tau_offset", "k_com", "k_trunk", "k_posture",
                    "w_contact", "w_swing", "w_com", "w_trunk", "tau_trunk", "tau_height",
                    "hold_tau", "tau_com", "tau_ground", "qdd_filter"):
            if getattr(self, key) <= 0:
                raise ValueError(f"QRefConfig.{key} must be > 0, got {getattr(self, key)}")
        if self.resync not in ("full", "base"):
            raise ValueError(f"QRefConfig.resync={self.resync!r}: valid full, base")
        if self.mode not in ("virtual", "measured"):
            raise ValueError(f"QRefConfig.mode={self.mode!r}: valid virtual, measured")
        if self.solve_every < 1:
            raise ValueError("QRefConfig.solve_every must be >= 1")
        if not 0.0 < self.fade <= 1.0:
            raise ValueError("QRefConfig.fade must be in (0, 1]")


@dataclass
class Plan:
    """What q_ref needs of the nominal gait (flat ground, sampled every ``dt``)."""

    dt: float
    foot_pos: np.ndarray  # (N, 2, 3) sole origins [left, right], m
    foot_rot: np.ndarray  # (N, 2, 3, 3) sole orientations
    com: np.ndarray  # (N, 3) multibody COM, m
    zmp: np.ndarray  # (N, 2) nominal ZMP on flat ground, m
    support: np.ndarray  # (N,) "left" | "right" | "double"

    @classmethod
    def from_gait(cls, gait) -> Plan:
        """From a :class:`~bipedrl.gait.nominal.NominalGait`."""
        q = np.asarray(gait.foot_quat, float).reshape(-1, 4)
        rot = np.array([pin.Quaternion(w, x, y, z).toRotationMatrix() for x, y, z, w in q])
        return cls(dt=float(gait.t[1] - gait.t[0]), foot_pos=np.asarray(gait.foot_pos, float),
                   foot_rot=rot.reshape(-1, 2, 3, 3), com=np.asarray(gait.com, float),
                   zmp=np.asarray(gait.zmp_model, float), support=np.asarray(gait.support))

    def index(self, t: float) -> int:
        return min(max(int(round(t / self.dt)), 0), len(self.support) - 1)

    def swing_foot(self, k: int) -> int:
        """Foot (0 left, 1 right) that swings at sample k, −1 in double support."""
        s = str(self.support[k])
        return 1 if s == "left" else 0 if s == "right" else -1

    def relative_swing(self, k: int, foot: int) -> tuple[np.ndarray, np.ndarray]:
        """(p (3,), R (3, 3)) of the swing sole in the nominal support sole's frame."""
        sup = 1 - foot
        Rs = self.foot_rot[k, sup]
        return (Rs.T @ (self.foot_pos[k, foot] - self.foot_pos[k, sup]),
                Rs.T @ self.foot_rot[k, foot])

    def swing_interval(self, k: int, foot: int) -> tuple[int, int]:
        """(first, last + 1) sample of the nominal swing of ``foot`` that contains k."""
        a = k
        while a > 0 and self.swing_foot(a - 1) == foot:
            a -= 1
        b = k
        n = len(self.support)
        while b < n and self.swing_foot(b) == foot:
            b += 1
        return a, b


def desired_zmp(zmp0: np.ndarray, xi: np.ndarray, xi0: np.ndarray, k_xi: float) -> np.ndarray:
    """COG–ZMP regulator: p_d = 0_zmp + k_ξ (ξ − ξ_0) (2,), m. With k_ξ > 1 the DCM error
    ξ − ξ_0 decays at the rate (k_ξ − 1) ω under the LIPM (ξ̇ = ω (ξ − p))."""
    return zmp0 + k_xi * (xi - xi0)


def lipm_step(c: np.ndarray, cd: np.ndarray, p: np.ndarray, omega: float,
              dt: float) -> tuple[np.ndarray, np.ndarray]:
    """One step dt of the linear inverted pendulum c̈ = ω² (c − p) with the ZMP p held:
    (c, ċ) after it (exact for constant p)."""
    ch, sh = math.cosh(omega * dt), math.sinh(omega * dt)
    e = c - p
    return p + e * ch + cd * (sh / omega), e * (omega * sh) + cd * ch


def pad_deflection(F: np.ndarray, k: float, t: float) -> np.ndarray:
    """Static pad deflection δ (m) of a corner carrying normal force F (N): k δ/(1 − δ/t) = F."""
    F = np.maximum(np.asarray(F, float), 0.0)
    return F / (k + F / t)


def ground_plane(corners: np.ndarray, forces: np.ndarray, normal_guess: np.ndarray, k: float,
                 t: float) -> tuple[np.ndarray, float]:
    """(n (3,), d) of the ground plane n·p = d under one foot: its four corners (4, 3) pushed back
    out of the pad along the normal by their deflection (forces (4,) N), least-squares plane."""
    n = normal_guess / np.linalg.norm(normal_guess)
    delta = pad_deflection(forces, k, t)
    for _ in range(2):  # the second pass pushes back along the fitted normal
        pts = corners + delta[:, None] * n  # (4, 3) on the undeformed ground
        c = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - c)
        n = vt[2] if vt[2] @ n > 0 else -vt[2]
    return n, float(n @ c)


def clip_to_polygon(p: np.ndarray, poly: np.ndarray, margin: float) -> np.ndarray:
    """``p`` (2,) moved into the convex CCW polygon (m, 2) shrunk by ``margin`` (m): the
    polygon is the intersection of the half-planes left of its edges, each shifted inwards by
    ``margin``; a few passes of projection onto the violated half-planes (exact for one
    violated edge, close at a vertex)."""
    q = np.asarray(p, float).copy()
    V = np.asarray(poly, float)
    if len(V) < 3:
        return V.mean(axis=0) if len(V) else q
    e = np.roll(V, -1, axis=0) - V
    n = np.column_stack([-e[:, 1], e[:, 0]]) / np.hypot(e[:, 0], e[:, 1])[:, None]  # inward
    for _ in range(4):
        d = np.einsum("ij,ij->i", q - V, n) - margin  # (m,) < 0: outside the shifted edge
        if d.min() >= -1e-9:
            break
        j = int(np.argmin(d))
        q -= d[j] * n[j]
    return q


def rotation_error(R_target: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(3,) e with exp([e]×) R = R_target (world axes), rad."""
    return pin.log3(R_target @ R.T)


@kernel
def _solve(A, b, w, nb, wp, qdp, mu):  # pragma: no cover - compiled
    """v (nv,) minimising Σ w_r (A_r v − b_r)² + wp Σ_j (v_j − qdp_j)² + mu |v|²: normal
    equations H v = g solved by Cholesky (H symmetric positive definite)."""
    m, n = A.shape
    H = np.zeros((n, n))
    g = np.zeros(n)
    for r in range(m):
        wr = w[r]
        for i in range(n):
            a = wr * A[r, i]
            if a == 0.0:
                continue
            g[i] += a * b[r]
            for j in range(i, n):
                H[i, j] += a * A[r, j]
    for i in range(n):
        H[i, i] += mu
        if i >= nb:
            H[i, i] += wp
            g[i] += wp * qdp[i - nb]
    v = cholesky_solve(H, g)  # H's upper triangle holds the normal matrix
    return v


def solve_reference(A, b, w, wp, qdp, mu) -> np.ndarray:
    """:func:`_solve` in numpy (the readable form; a test checks the two agree)."""
    n = A.shape[1]
    H = A.T @ (w[:, None] * A) + mu * np.eye(n)
    H[N_BASE:, N_BASE:] += wp * np.eye(n - N_BASE)
    g = A.T @ (w * b)
    g[N_BASE:] += wp * qdp
    return np.linalg.solve(H, g)


class QRefGenerator:
    """q_ref, q̇_ref, q̈_ref each control step (module docstring). Call :meth:`reference` after
    ``model.update(state)`` of this step; it returns the :class:`Reference` with q0, q̇0, q̈0
    replaced by q_ref, q̇_ref, q̈_ref (the nominal ZMP and forces unchanged)."""

    def __init__(self, model: RobotModel, plan: Plan, cfg: QRefConfig, dt: float):
        self.m = model
        self.plan = plan
        self.cfg = cfg
        self.dt = dt
        self._dts = dt * cfg.solve_every  # time between two solves, s
        self.data = model.model.createData()  # the virtual robot's
        self.data_meas = model.model.createData()  # the measured robot's COM
        self.sole = foot_sole_offset(model.params)  # (3,) sole origin in the foot frame
        self.omega = math.sqrt(9.81 / cfg.com_height)
        self.upper_id = model.model.getFrameId("upper_trunk")
        self._phase = DebouncedContact(cfg.touchdown_force, cfg.liftoff_force, cfg.debounce)
        self.reset_episode()

    @property
    def contact(self) -> np.ndarray:
        """(2,) debounced contact of [left, right] (the detector's own array)."""
        return self._phase.contact

    # --- episode state -------------------------------------------------------------
    def reset_episode(self) -> None:
        self._n = 0  # control steps since the last solve
        self.q_v: Any = None  # (25,) virtual configuration (None before the first step)
        self.v = np.zeros(NV)
        self.qdd = np.zeros(NV - N_BASE)
        self._phase.reset()  # the debounced contacts (``self.contact``)
        self.hold_p = np.zeros((2, 3))  # held sole poses of contact feet, world
        self.hold_R = np.tile(np.eye(3), (2, 1, 1))
        self.n_g = np.array([0.0, 0.0, 1.0])  # ground plane n·p = d (estimate)
        self.d_g = 0.0
        self.swing = -1  # foot on a swing path, −1 none
        self.lift = (np.zeros(3), np.zeros(3))  # offset at lift-off (position, rotation vector)
        self.frame = (np.zeros(3), np.eye(3))  # ground frame under the support foot
        self.descent = 0.0  # m descended past the nominal swing end
        self.late: tuple[np.ndarray, np.ndarray] | None = None  # start pose of a descent
        self.phase = 0.0  # progress of the current swing along its nominal interval
        self.target_prev: np.ndarray | None = None
        self.c_r = np.zeros(2)
        self.z_r = 0.0  # COM height target, m
        self._xi_end: np.ndarray | None = None  # nominal DCM held past the end of the gait
        self.dz = 0.0  # foot height difference of the force difference control, m
        self.err_f = 0.0  # its low-passed force error, N
        self.cd_r = np.zeros(2)
        self.p_d = np.zeros(2)
        self.touchdown_t = [math.nan, math.nan]  # last measured touch-down of each foot, s
        self._done: dict[int, int] = {}  # foot -> first sample of its last swing started
        self._prev_swing = -1
        self._last_swing = -1  # the foot of the last nominal swing started
        self.lifted: list[int] = []
        self.off_p = np.zeros(3)  # low-passed measured swing sole: position, m
        self.off_r = np.zeros(3)  # and orientation (rotation vector), rad
        self._fresh = True
        self.R_trunk = np.eye(3)  # trunk orientation target (upright, after a re-sync blended)

    # --- helpers ----------------------------------------------------------------------
    def sole_pose(self, data, foot: int) -> tuple[np.ndarray, np.ndarray]:
        oMi = data.oMi[self.m.foot_joint_ids[foot]]
        return oMi.translation + oMi.rotation @ self.sole, oMi.rotation.copy()

    def sole_jacobian(self, data, q, foot: int) -> np.ndarray:
        """(6, 24) [v_sole; ω] world-aligned of the sole origin: J_lin − [r]× J_ang."""
        jid = self.m.foot_joint_ids[foot]
        J = pin.getJointJacobian(self.m.model, data, jid, pin.LOCAL_WORLD_ALIGNED)
        r = data.oMi[jid].rotation @ self.sole
        J[:3] -= pin.skew(r) @ J[3:]  # [r]× J_ang
        return J

    def _update_contact(self, fz: np.ndarray, state: State) -> list[int]:
        """Debounced contact of each foot; returns the feet that touched down this step (and
        notes in ``self.lifted`` those that left the ground)."""
        landed, self.lifted = self._phase.update(fz)
        for i in landed:
            self.touchdown_t[i] = state.t
        return landed

    def _ground(self, state: State, first: bool) -> None:
        """Low-pass estimate of the ground plane from every foot with all four corners loaded
        (the first estimate unfiltered, from the sole normal of the most loaded foot)."""
        a = self._dts / self.cfg.tau_ground
        if first:
            i = int(np.argmax(state.foot_normal_force()))
            self.n_g = self.m.foot_rot[i][:, 2].copy()
            self.n_g, self.d_g = ground_plane(state.corner_points[i], state.sole_forces[i],
                                              self.n_g, self.cfg.pad_k, self.cfg.pad_thickness)
        for i in (0, 1):
            f = state.sole_forces[i]
            if np.all(f > 5.0):
                n, d = ground_plane(state.corner_points[i], f, self.n_g, self.cfg.pad_k,
                                    self.cfg.pad_thickness)
                self.n_g = self.n_g + a * (n - self.n_g)
                self.n_g /= np.linalg.norm(self.n_g)
                self.d_g = self.d_g + a * (d - self.d_g)

    def ground_frame(self, p: np.ndarray, R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(origin, R) of the ground frame under a sole at (p, R): origin = p projected onto the
        ground plane, z = ground normal, x = the sole's x projected onto the plane."""
        n = self.n_g
        o = p - (n @ p - self.d_g) * n
        x = R[:, 0] - (R[:, 0] @ n) * n
        x /= np.linalg.norm(x)
        return o, np.column_stack([x, np.cross(n, x), n])

    # --- the step --------------------------------------------------------------------
    def reference(self, state: State, ref: Reference) -> Reference:
        c, m = self.cfg, self.m
        model = m.model
        q_meas = m.q_pin  # filled by model.update(state) this step
        fz = state.foot_normal_force()
        first = self.q_v is None
        if first:
            self.q_v = q_meas.copy()
            self.R_trunk = pin.Quaternion(q_meas[6], q_meas[3], q_meas[4],
                                          q_meas[5]).toRotationMatrix()
            pin.centerOfMass(model, self.data_meas, q_meas, m.v_pin, False)
            self.z_r = float(self.data_meas.com[0][2])
            self.c_r = self.data_meas.com[0][:2].copy()  # the regulator restarts from the
            self.cd_r = self.data_meas.vcom[0][:2].copy()  # measured COM (no jump of q_ref)
            for i in (0, 1):
                self.contact[i] = fz[i] > c.touchdown_force
        landed = self._update_contact(fz, state)
        self._n += 1
        if not (first or landed or self.lifted) and self._n < c.solve_every:
            # between two solves: q_ref moves on with q̇_ref (the IK runs every solve_every
            # control steps; the phase logic above runs every step)
            self.q_v = pin.integrate(model, self.q_v, self.v * self.dt)
            return Reference(q0=self.q_v[7:].copy(), dq0=self.v[N_BASE:].copy(),
                             ddq0=self.qdd.copy(), zmp0=ref.zmp0,
                             sole_forces0=ref.sole_forces0, support=ref.support,
                             F0_landing=ref.F0_landing)
        dt = self._dts = max(self._n, 1) * self.dt  # the integrations below span the time
        self._n = 0  # since the last solve
        self._ground(state, first)
        meas = [(m.foot_pos[i] + m.foot_rot[i] @ self.sole, m.foot_rot[i]) for i in (0, 1)]
        if first:
            for i in (0, 1):
                self.hold_p[i], self.hold_R[i] = meas[i][0].copy(), meas[i][1].copy()
        if landed:  # a landed foot's target is where it landed. With two feet down q_ref must
            # close the chain through the REAL feet (the virtual robot differs from the real one
            # by the support foot's rocking, which the swing task compensated): the virtual
            # robot is re-synchronised to the measured configuration and both feet are held
            # where they are (measured: holding the virtual poses left a 0.05 rad leg error
            # the two legs fought over, and the pads bounced at 1.7 kN).
            if c.resync == "full":
                self.q_v = q_meas.copy()
            else:  # "base": the virtual robot is moved rigidly so that its support sole lies
                # on the measured one; its joints (and so P1's tracking errors, which the
                # compensator's torques hold) are kept
                sup = [i for i in (0, 1) if i not in landed]
                i0 = sup[0] if sup else landed[0]
                pin.forwardKinematics(model, self.data, self.q_v)
                p_v, R_v = self.sole_pose(self.data, i0)
                Rd = meas[i0][1] @ R_v.T
                Rb = pin.Quaternion(self.q_v[6], self.q_v[3], self.q_v[4],
                                    self.q_v[5]).toRotationMatrix()
                qb = pin.Quaternion(Rd @ Rb)
                self.q_v[:3] = meas[i0][0] + Rd @ (self.q_v[:3] - p_v)
                self.q_v[3:7] = [qb.x, qb.y, qb.z, qb.w]
            self.R_trunk = pin.Quaternion(self.q_v[6], self.q_v[3], self.q_v[4],
                                          self.q_v[5]).toRotationMatrix()
            pin.centerOfMass(model, self.data_meas, q_meas, m.v_pin, False)
            self.z_r = float(self.data_meas.com[0][2])
            self.c_r = self.data_meas.com[0][:2].copy()  # the regulator restarts from the
            self.cd_r = self.data_meas.vcom[0][:2].copy()  # measured COM (no jump of q_ref)
            pin.forwardKinematics(model, self.data, self.q_v)
            for i in (0, 1):
                if self.contact[i] and c.resync == "base":
                    self.hold_p[i], self.hold_R[i] = self.sole_pose(self.data, i)
                elif self.contact[i]:
                    self.hold_p[i], self.hold_R[i] = meas[i][0].copy(), meas[i][1].copy()
            if self.swing in landed:
                self.swing = -1
        a = dt / c.hold_tau
        a_rot = min(1.0, dt / c.hold_tau_double) if self.contact.all() else a
        for i in (0, 1):
            if self.contact[i]:  # held pose drifts slowly to the measured pose (the
                # orientation quickly in double support: the feet comply with the moments of
                # the weight transfer instead of the ankles fighting them; measured: a held
                # rear foot rolled 44 mrad on its inner edge in 25 ms and threw the robot)
                self.hold_p[i] += a * (meas[i][0] - self.hold_p[i])
                self.hold_R[i] = self.hold_R[i] @ pin.exp3(a_rot * pin.log3(self.hold_R[i].T
                                                                             @ meas[i][1]))

        self._force_difference(fz, state)

        # --- phase: the nominal swing foot leaves when the plan says, lands when it feels it
        k = self.plan.index(state.t)
        sw = self.plan.swing_foot(k)
        if sw >= 0 and self.swing != sw:
            start = self.plan.swing_interval(k, sw)[0]
            if start != self._done.get(sw):  # a new nominal swing (not one already landed)
                self._lift_off(sw, k, meas)
                self._done[sw] = start
        for i in self.lifted:  # a landed foot lost its contact (a touch-down that was only a
            # graze, or a bounce): it goes on along its path, and past its end descends along
            # the ground normal until it feels the ground again (measured: holding it where it
            # grazed left the body on one leg, which the COM task then extended into a hop)
            if i != self.swing and i in self._done and i == self._last_swing:
                self.swing = i
                pin.forwardKinematics(model, self.data, self.q_v)
                self.late = self.sole_pose(self.data, i)  # descend from where it is
                self.descent = 0.0
                self._fresh = True
        if c.mode == "measured":  # the tasks at the measured configuration (module docstring)
            self.q_v = q_meas.copy()
        q_v = self.q_v
        pin.computeJointJacobians(model, self.data, q_v)  # also the forward kinematics
        rows, rhs, wts = [], [], []
        ffs, errs = [], []  # the feed-forward and the error of each row (measured mode)
        for i in (0, 1):
            p_v, R_v = self.sole_pose(self.data, i)
            J = self.sole_jacobian(self.data, q_v, i)
            if i == self.swing:
                p_t, R_t = self._swing_target(i, k, state.t)
                w = c.w_swing
            else:
                p_t, R_t = self.hold_p[i], self.hold_R[i]
                w = c.w_contact
            ff = np.zeros(6)
            if i == self.swing:
                if self.target_prev is not None and self._prev_swing == i:  # feed-forward
                    ff[:3] = (p_t - self.target_prev[:3]) / dt
                    ff[3:] = pin.log3(R_t @ pin.exp3(self.target_prev[3:]).T) / dt
                self.target_prev = np.concatenate([p_t, pin.log3(R_t)])
                # closed on the MEASURED swing sole (low-passed): the real body differs from
                # the virtual one by the support foot's rocking on its pad (≈ 4 mm at the
                # landing foot for 10 mrad); the virtual robot integrates the error
                if c.mode == "measured":
                    p_m, R_m = p_v, R_v
                else:
                    p_m, R_m = self._measured_swing(meas[i])
                e = np.concatenate([p_t - p_m, rotation_error(R_t, R_m)])
                gain = c.k_swing
            else:
                p_t = p_t + (0.5 if i == 0 else -0.5) * self.dz * self.n_g
                e = np.concatenate([p_t - p_v, rotation_error(R_t, R_v)])
                gain = c.k_foot
            rows.append(J)
            rhs.append(ff + gain * e)
            ffs.append(ff)
            errs.append(e)
            wts.append(np.full(6, w))
        self._prev_swing = self.swing
        # COM (x, y) by the COG–ZMP regulator
        com_v = pin.centerOfMass(model, self.data, q_v, False)
        Jc = pin.jacobianCenterOfMass(model, self.data, q_v, False)  # (3, 24)
        self._com_reference(state, ref, k, first)
        # height: the nominal COM height above the (estimated) ground under the reference COM,
        # approached with tau_height (without it the free pelvis height drifted up 3 mm in
        # single support and the support foot left its pad before the touch-down)
        n = self.n_g
        z_g = (self.d_g - n[0] * self.c_r[0] - n[1] * self.c_r[1]) / n[2]
        h = z_g + self.plan.com[k, 2]
        if first:
            self.z_r = float(com_v[2])
        self.z_r += (dt / c.tau_height) * (h - self.z_r)
        zd = -(n[0] * self.cd_r[0] + n[1] * self.cd_r[1]) / n[2]
        rows.append(Jc)
        e_c = np.array([self.c_r[0] - com_v[0], self.c_r[1] - com_v[1], self.z_r - com_v[2]])
        ff_c = np.array([self.cd_r[0], self.cd_r[1], zd])
        rhs.append(ff_c + c.k_com * e_c)
        ffs.append(ff_c)
        errs.append(e_c)
        single = self.contact.sum() < 2
        w_xy = c.w_com if (c.com_task_single or not single) else 0.0
        wts.append(np.array([w_xy, w_xy, c.w_height]))
        # trunk upright in the world: ω_world = R ω_loc -> J = [0 R 0]
        Rb = pin.Quaternion(q_v[6], q_v[3], q_v[4], q_v[5]).toRotationMatrix()
        Jt = np.zeros((3, NV))
        Jt[:, 3:6] = Rb
        rows.append(Jt)
        up = np.eye(3)
        self.R_trunk = self.R_trunk @ pin.exp3((dt / c.tau_trunk) * pin.log3(self.R_trunk.T @ up))
        if c.trunk_measured and c.mode == "virtual":  # closed on the MEASURED pelvis (P2's
            # torques tilt and turn the real body away from the virtual one: measured 50 mrad of
            # yaw at the touch-down)
            R_m = pin.Quaternion(q_meas[6], q_meas[3], q_meas[4], q_meas[5]).toRotationMatrix()
            e_t = rotation_error(self.R_trunk, R_m)
            rhs.append(c.k_trunk_measured * e_t)
        else:
            e_t = rotation_error(self.R_trunk, Rb)
            rhs.append(c.k_trunk * e_t)
        ffs.append(np.zeros(3))
        errs.append(e_t)
        wts.append(np.full(3, c.w_trunk))
        if c.w_upper > 0.0:  # the upper trunk (≈ 40 kg above the waist) upright too: without
            # it the IK bent the waist by 0.2 rad in single support to move the COM
            fid = self.upper_id
            pin.updateFramePlacement(model, self.data, fid)
            Ju = pin.getFrameJacobian(model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)[3:]
            e_u = rotation_error(self.R_trunk, self.data.oMf[fid].rotation)
            rows.append(Ju)
            rhs.append(c.k_trunk * e_u)
            ffs.append(np.zeros(3))
            errs.append(e_u)
            wts.append(np.full(3, c.w_upper))
        A = np.vstack(rows)  # (17, 24)
        assert A.shape[0] == sum(len(x) for x in wts)
        b = np.concatenate(rhs)
        w_all = np.concatenate(wts)
        if c.mode == "measured":
            # q_ref = q + Δq with Δq closing every task error at once (P1's stiffness does the
            # dynamics), q̇_ref from the feed-forward velocities
            dqp = _solve(A, np.concatenate(errs), w_all, N_BASE, c.w_posture,
                         ref.q0 - q_v[7:],
                         c.damping)
            v = _solve(A, np.concatenate(ffs), w_all, N_BASE, c.w_posture, ref.dq0, c.damping)
            beta = dt / (c.qdd_filter + dt)
            if not first:
                self.qdd += beta * ((v[N_BASE:] - self.v[N_BASE:]) / dt - self.qdd)
            self.v = v
            self.q_v = pin.integrate(model, q_v, dqp)
            return Reference(q0=self.q_v[7:].copy(), dq0=v[N_BASE:].copy(),
                             ddq0=self.qdd.copy(), zmp0=ref.zmp0,
                             sole_forces0=ref.sole_forces0, support=ref.support,
                             F0_landing=ref.F0_landing)
        qdp = ref.dq0 + c.k_posture * (ref.q0 - q_v[7:])
        v = _solve(A, b, w_all, N_BASE, c.w_posture, qdp, c.damping)
        # q̈_ref: low-pass of d/dt q̇_ref
        beta = dt / (c.qdd_filter + dt)
        if not first:
            self.qdd += beta * ((v[N_BASE:] - self.v[N_BASE:]) / dt - self.qdd)
        self.v = v
        self.q_v = pin.integrate(model, q_v, v * self.dt)
        return Reference(q0=self.q_v[7:].copy(), dq0=v[N_BASE:].copy(), ddq0=self.qdd.copy(),
                         zmp0=ref.zmp0, sole_forces0=ref.sole_forces0, support=ref.support,
                         F0_landing=ref.F0_landing)

    @property
    def p2_weight(self) -> float:
        """Weight of P2 from the swing's progress: 1 until ``p2_off[0]`` of the swing, 0 from
        ``p2_off[1]`` on and while no foot swings (the landing and the weight transfer are the
        kinematic COM task's)."""
        a, b = self.cfg.p2_off
        if self.cfg.p2_in_double:
            return 1.0
        if self.swing < 0:
            return 0.0 if self.contact.all() else 1.0
        return float(np.clip((b - self.phase) / max(b - a, 1e-9), 0.0, 1.0))

    def _force_difference(self, fz: np.ndarray, state: State) -> None:
        """Foot force difference control (Kajita 2010; lipm_walking_controller's Stabilizer):
        in double support the held feet move apart along the ground normal by dz, with
        ḋz = A [(F_L − F_R) − (F_L,d − F_R,d)] − dz/τ, the desired forces sharing the measured
        total so that the ZMP goes to p_d (:func:`~bipedrl.control.double_support.zmp_shares`);
        dz leaks back to 0 outside double support."""
        c = self.cfg
        if self.contact.all() and c.admittance > 0.0:
            from bipedrl.control.double_support import zmp_shares

            centres = state.corner_points.mean(axis=1)
            w = zmp_shares(self.p_d, centres, 0.05)
            F = float(fz.sum())
            err = (fz[0] - fz[1]) - (w[0] - w[1]) * F
            if c.tau_dz_filter > 0.0:  # low-pass: the pads' vertical mode kept out of the loop
                self.err_f += min(1.0, self._dts / c.tau_dz_filter) * (err - self.err_f)
                err = self.err_f
            self.dz += self._dts * (c.admittance * err - self.dz / c.tau_dz)
        else:
            self.dz -= self._dts * self.dz / c.tau_dz
            self.err_f = 0.0
        self.dz = float(np.clip(self.dz, -c.dz_max, c.dz_max))

    def _measured_swing(self, meas) -> tuple[np.ndarray, np.ndarray]:
        """The measured swing sole pose, low-passed with ``tau_offset`` (the pad's vertical mode
        of the support foot, ≈ 12 Hz, is kept out of the loop)."""
        p_m, R_m = meas
        if self._fresh:
            self.off_p, self.off_r, self._fresh = p_m.copy(), pin.log3(R_m), False
        a = self._dts / self.cfg.tau_offset
        self.off_p += a * (p_m - self.off_p)
        R_f = pin.exp3(self.off_r)
        self.off_r = pin.log3(R_f @ pin.exp3(a * pin.log3(R_f.T @ R_m)))
        return self.off_p, pin.exp3(self.off_r)

    def _lift_off(self, foot: int, k: int, meas) -> None:
        """Start the swing of ``foot``: latch the ground frame under the support foot and the
        offset of the real foot from its path (faded out over the swing)."""
        sup = 1 - foot
        self.swing = foot
        self.late = None
        self._last_swing = foot
        self.contact[foot] = False
        self.descent = 0.0
        self.frame = self.ground_frame(self.hold_p[sup], self.hold_R[sup])
        self._interval = self.plan.swing_interval(k, foot)
        p_rel, R_rel = self.plan.relative_swing(k, foot)
        o, Rg = self.frame
        p_nom, R_nom = o + Rg @ p_rel, Rg @ R_rel
        p, R = meas[foot]
        self.lift = (p - p_nom, pin.log3(R @ R_nom.T))
        self._fresh = True

    def _swing_target(self, foot: int, k: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The swing sole's target: its path in the latched ground frame; once the nominal swing
        has ended (late) or the foot has touched once (a graze or a bounce), a descent along
        the ground normal at ``descent_speed`` from where it was, until it feels the ground."""
        a, b = self._interval
        o, Rg = self.frame
        if self.late is None and not (k < b and self.plan.swing_foot(k) == foot):
            p_rel, R_rel = self.plan.relative_swing(b - 1, foot)  # the end of the path
            p_rel = p_rel + np.array([0.0, 0.0, self.cfg.landing_offset])
            self.late = (o + Rg @ p_rel, Rg @ R_rel)
            self.descent = 0.0
        self.phase = (k - a) / max(b - a, 1)
        if self.late is not None:
            self.descent += self.cfg.descent_speed * self._dts
            return self.late[0] - self.descent * self.n_g, self.late[1]
        p_rel, R_rel = self.plan.relative_swing(k, foot)
        s = (k - a) / max(b - a, 1)
        p_rel = p_rel + np.array([0.0, 0.0, self.cfg.landing_offset * s])
        fade = max(0.0, 1.0 - s / self.cfg.fade)
        fade = fade * fade * (3 - 2 * fade)  # smooth
        p = o + Rg @ p_rel + fade * self.lift[0]
        R = pin.exp3(fade * self.lift[1]) @ Rg @ R_rel
        return p, R

    def _com_reference(self, state: State, ref: Reference, k: int, first: bool) -> None:
        """The COG–ZMP regulator: integrate c_r by the LIPM with the clipped desired ZMP p_d."""
        c, dt, w = self.cfg, self._dts, self.omega
        model = self.m.model
        pin.centerOfMass(model, self.data_meas, self.m.q_pin, self.m.v_pin, False)
        com, vcom = self.data_meas.com[0][:2], self.data_meas.vcom[0][:2]
        if first:
            self.c_r, self.cd_r = com.copy(), vcom.copy()
        pl = self.plan
        n = len(pl.support)
        ended = k >= n - 1
        k = min(k, n - 2)
        off = pl.com[k, :2] - pl.zmp[k]  # nominal COM relative to the nominal ZMP
        c0 = ref.zmp0 + off  # gravity-consistent nominal COM in the world
        cd0 = (pl.com[k + 1, :2] - pl.com[k, :2]) / pl.dt
        xi0 = c0 + cd0 / w
        p_nom = ref.zmp0
        if ended:  # past the end of the gait the reference holds still: its DCM stays where it
            # was and the nominal ZMP sits on it (a COM at rest with the velocity dropped to 0
            # moved ξ_0 back by ċ_0/ω ≈ 0.16 m at once, and p_d onto the edge: the robot hopped)
            if self._xi_end is None:
                self._xi_end = xi0.copy()
            xi0 = p_nom = self._xi_end
        if not c.com_task_single and self.contact.sum() < 2:
            # single support without a COM task: P2 is the actuator of the DCM feedback, on the
            # measured DCM; the reference restarts from the measured COM at each step
            self.c_r, self.cd_r = com.copy(), vcom.copy()
        xi = self.c_r + self.cd_r / w
        k_dcm = c.k_dcm if self.contact.sum() < 2 else c.k_dcm_double
        self.p_d = self._clip_to_soles(desired_zmp(p_nom, xi, xi0, k_dcm), state)
        p_eff = self.p_d
        if c.com_acc_max > 0.0:  # the reference COM accelerates at most com_acc_max: the
            # LIPM acceleration ω² (c − p) is bounded by moving p towards c
            e = self.c_r - self.p_d
            a = w * w * float(np.linalg.norm(e))
            if a > c.com_acc_max:
                p_eff = self.c_r - e * (c.com_acc_max / a)
        self.c_r, self.cd_r = lipm_step(self.c_r, self.cd_r, p_eff, w, dt)
        a = dt / c.tau_com
        self.c_r += a * (com - self.c_r)
        self.cd_r += a * (vcom - self.cd_r)

    def _clip_to_soles(self, p: np.ndarray, state: State) -> np.ndarray:
        """p clipped into the support polygon of the feet in contact (the convex hull of their
        corners: a bounding box of two feet put the desired ZMP outside the real polygon in
        double support and tipped the rear foot) shrunk by ``zmp_margin``."""
        feet = [i for i in (0, 1) if self.contact[i]]
        if not feet:
            return p
        if len(feet) == 1:  # one sole: its corners 1, 3, 4, 2 are counter-clockwise (Fig. 3a)
            poly = state.corner_points[feet[0]][[0, 2, 3, 1], :2]
        else:
            poly = support_polygon(state.corner_points, self.contact)
        return clip_to_polygon(p, poly, self.cfg.zmp_margin)


__all__ = ["Plan", "QRefConfig", "QRefGenerator", "clip_to_polygon", "desired_zmp",
           "ground_plane", "lipm_step", "pad_deflection", "solve_reference"]
