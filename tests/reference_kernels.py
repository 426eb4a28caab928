"""numpy reference forms of bipedrl's compiled kernels (:mod:`bipedrl.jit`): the readable
law each kernel implements, which only the tests call (they check the kernel against it).

* :func:`p1_torques` — P1 of eq. 3 (``bipedrl.control.tracking._p1_kernel``);
* :func:`garic_learn`, :func:`garic_act` — the GARIC learner's TD(λ) step and ASN
  (``bipedrl.control.compensator.kernels.td_update``, ``act``), with :func:`trace_update`,
  :func:`aen_value_grad`, :func:`aen_value`, :func:`rule_grads`, :func:`project_centres`;
* :func:`signed_distance_batch` — the ZMP's signed distance to the support polygon
  (``bipedrl.balance.polygon.signed_distance_batch``);
* :func:`fill_row` — one metrics row (``bipedrl.experiment.run._record_step``);
* :func:`cop_control` — q_ref's ankle CoP loop (``bipedrl.control.qref.cop.ankle_cop_loop``);
* :func:`leg_angles` (with :func:`tilt`) — q_ref's leg IK
  (``bipedrl.control.qref.targets.leg_kernel``); :func:`centre_of_pressure`;
* :class:`NumpyFootholdQRef` — q_ref's step (``bipedrl.control.qref.kernel.footholds_step``);
* :func:`pad_forces_vectorised` — the elastic pads' law (``bipedrl.sim.footpad._pad_kernel``);
* :func:`corner_kinematics_reference` — the sole corners' kinematics
  (``bipedrl.sim.biped._corner_kernel``);
* :func:`classify`, :func:`foot_cop`, :func:`moment_deviation`, :func:`support_polygon`,
  :func:`in_zone`, :func:`zone_level`, :func:`ground_moment_change`, :func:`sole_corners`,
  :func:`spring_force`, :func:`standing_pelvis_height`, :func:`read_config_yaml` — the
  one-sample numpy forms of what the loop computes in batches or kernels (support, CoP,
  ΔM, polygon zones, eq. 9/10's adjoint, the pad spring), and small readers the tests use.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin

from bipedrl.balance.polygon import _PAIRS, SafetyZones, convex_hull, signed_distance
from bipedrl.balance.zmp import _EPS_F
from bipedrl.control.compensator.anfis import MIN_GAP, N_OUT, eval_rules
from bipedrl.control.compensator.distribute import Mode, distribution_matrix
from bipedrl.control.compensator.garic import GaricCompensator
from bipedrl.control.qref import FootholdQRef
from bipedrl.control.qref.cop import ankle_cop_loop
from bipedrl.control.qref.targets import ANKLE_PITCH, ANKLE_ROLL, leg_kernel, quat_matrix
from bipedrl.control.tracking import ComputedTorque
from bipedrl.experiment.run import _B, _BASE_T, _C0, _DQ, _F0, _FW, _Q, _QMOD
from bipedrl.gait.ik import leg_ik
from bipedrl.model.dynamics import N_BASE
from bipedrl.recording.columns import COL, PHASES, SUPPORTS
from bipedrl.robot.frames import quat_to_matrix
from bipedrl.robot.joints import LEG_SLICES
from bipedrl.robot.params import RobotParams
from bipedrl.sim.footpad import _FLIP, _KNEE, FootpadParams, PadState
from bipedrl.state import Reference, State


def p1_torques(self: ComputedTorque, state: State, ref: Reference) -> np.ndarray:
    """:meth:`~bipedrl.control.tracking.ComputedTorque.torques` in numpy (eq. 3, the readable
    form of ``_p1_kernel``)."""
    m = self.model
    if self.update_model:
        m.update(state)
    # eq. 3, stable sign (see the module docstring of tracking.py): ë + Kv ė + Kp e = 0
    qdd = ref.ddq0 - self.kv * (state.dq - ref.dq0) - self.kp * (state.q - ref.q0)
    Jtf = m.contact_generalized_force(state.corner_forces)  # (24,) Ĵᵀ F, measured now
    b = N_BASE
    rhs = Jtf[:b] - self._h_b - self._M_bj @ qdd  # (6,) N, N·m
    a_b = np.linalg.solve(self._M_bb, rhs)  # (6,) base acceleration, local coordinates
    self.qdd_cmd, self.a_base = qdd, a_b
    return self._M_jb @ a_b + self._M_jj @ qdd + self._h_j - Jtf[b:]


def trace_update(z: np.ndarray, grad: np.ndarray, gamma: float, lam: float) -> np.ndarray:
    """Accumulating eligibility (eq. 5–6 for one-hot grad), in place: z ← γλ z + grad."""
    z *= gamma * lam
    z += grad
    return z


def aen_value_grad(
    x: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """v and ∂v/∂A (5, n), ∂v/∂B (n,), ∂v/∂C (5,) for one input x (n,) (numpy, hand-derived)."""
    y = 1.0 / (1.0 + np.exp(-(A @ x)))  # (5,)
    v = float(B @ x + C @ y)
    gA = np.outer(C * y * (1.0 - y), x)  # (5, n)
    return v, gA, x, y


def aen_value(x: np.ndarray, A: np.ndarray, B: np.ndarray, C: np.ndarray) -> float:
    """v of one input x (n,) (numpy forward only)."""
    return float(B @ x + C @ (1.0 / (1.0 + np.exp(-(A @ x)))))


def rule_grads(cache: tuple, g_p: np.ndarray, g_c: np.ndarray, scale: float = 1.0) -> None:
    """Add ``scale`` × the gradients of the normalised outputs to the accumulators, in place.

    g_p (5, 5): ∂y_o/∂p[o, i, j] = w_ij, the same for both outputs o.
    g_c (2, 2, 5): [o, input, k] ∂y_o/∂c_input,k. On segment k with q_a = Σ_b μy_b p[o, a, b]:
    ∂y/∂c_k = (1 − t)(q_k − q_{k+1})/h, ∂y/∂c_{k+1} = t (q_k − q_{k+1})/h (0 on a shoulder).
    """
    kx, tx, ihx, ky, ty, ihy, mx0, mx1, my0, my1, qx, qy = cache
    g_p[kx, ky] += scale * mx0 * my0
    g_p[kx, ky + 1] += scale * mx0 * my1
    g_p[kx + 1, ky] += scale * mx1 * my0
    g_p[kx + 1, ky + 1] += scale * mx1 * my1
    for o in range(N_OUT):
        if ihx:
            dq = (qx[o][0] - qx[o][1]) * ihx * scale
            g_c[o, 0, kx] += (1.0 - tx) * dq
            g_c[o, 0, kx + 1] += tx * dq
        if ihy:
            dr = (qy[o][0] - qy[o][1]) * ihy * scale
            g_c[o, 1, ky] += (1.0 - ty) * dr
            g_c[o, 1, ky + 1] += ty * dr


def project_centres(c: np.ndarray, gap: float = MIN_GAP) -> None:
    """Keep each row of centres (n, 5) ordered: c_{k+1} ≥ c_k + gap, in place (left to right)."""
    for k in range(1, c.shape[-1]):
        np.maximum(c[..., k], c[..., k - 1] + gap, out=c[..., k])


def garic_learn(self: GaricCompensator, R_bar: float, x: np.ndarray | None,
                v_terminal: float | None) -> None:
    """The numpy form of ``GaricCompensator._learn`` (``kernels.td_update``)."""
    cfg, w, r = self.config, self._w, self._r
    A, B, C = w.A, w.B, w.C
    v_old, gA, gB, gC = aen_value_grad(w.x_prev, A, B, C)
    v_next = aen_value(x, A, B, C) if x is not None else float(v_terminal or 0.0)
    R_hat = R_bar + cfg.gamma * v_next - v_old  # eq. 4
    gl = cfg.gamma * cfg.lam
    trace_update(w.z_A, gA, cfg.gamma, cfg.lam)  # eq. 5–6
    trace_update(w.z_B, gB, cfg.gamma, cfg.lam)
    trace_update(w.z_C, gC, cfg.gamma, cfg.lam)
    R_step = min(max(R_hat, -cfg.td_clip), cfg.td_clip)  # fall guard (td_clip)
    step = cfg.lr_critic * R_step  # eq. 7: weights move by β R̂ e
    A += step * w.z_A
    B += step * w.z_B
    C += step * w.z_C
    # actor (SRV unit): z_θ ← γλ z_θ + n ⊙ ∂μ̄/∂θ ; θ ← θ − α R̂ z_θ
    zp, zc = w.z_p, w.z_c
    zp *= gl
    zc *= gl
    if r.explored and r.n_g:
        inv = 1.0 / r.n_g
        n0, n1 = w.noise
        zp[0] += (n0 * inv) * w.g_p
        zp[1] += (n1 * inv) * w.g_p
        zc += (n0 * inv) * w.g_c[0] + (n1 * inv) * w.g_c[1]
    p, c = w.p, w.c
    p -= (cfg.lr_actor * R_step) * zp
    if math.isfinite(cfg.p_max):  # consequents within the actuator limit
        lim = cfg.p_max / w.s_out
        np.clip(p, -lim, lim, out=p)
    if cfg.lr_antecedent:
        c -= (cfg.lr_antecedent * R_step) * zc
        project_centres(c)
    r.R_hat = R_hat
    r.v = aen_value(x, A, B, C) if x is not None else v_next


def garic_act(self: GaricCompensator, ux: float, uy: float,
              accumulate: bool) -> tuple[float, float]:
    """The numpy form of ``GaricCompensator._act`` (``kernels.act``: ``anfis.eval_rules``,
    ``anfis.rule_grads``)."""
    w = self._w
    y, cache = eval_rules(ux, uy, w.c[0].tolist(), w.c[1].tolist(), w.p)
    if accumulate:
        rule_grads(cache, w.g_p, w.g_c)
    return y[0], y[1]


def signed_distance_batch(points: np.ndarray, mask: np.ndarray, z: np.ndarray) -> np.ndarray:
    """:func:`bipedrl.balance.polygon.signed_distance_batch` in numpy."""
    P = np.asarray(points, float)  # (n, 8, 2)
    M = np.asarray(mask, bool)  # (n, 8)
    z = np.asarray(z, float)  # (n, 2)
    a, b = P[:, _PAIRS[:, 0]], P[:, _PAIRS[:, 1]]  # (n, 28, 2)
    e = b - a
    L = np.hypot(e[..., 0], e[..., 1])
    valid = M[:, _PAIRS[:, 0]] & M[:, _PAIRS[:, 1]] & (L > 1e-9)  # (n, 28)
    u = np.stack([e[..., 1], -e[..., 0]], axis=-1) / np.where(L > 1e-9, L, 1.0)[..., None]
    u = np.concatenate([u, -u], axis=1)  # (n, 56, 2) both orientations
    a2 = np.concatenate([a, a], axis=1)
    b2 = np.concatenate([b, b], axis=1)
    valid2 = np.concatenate([valid, valid], axis=1)
    proj = np.einsum("nck,nmk->ncm", u, P)  # (n, 56, 8) u·p_k
    proj = np.where(M[:, None, :], proj, -np.inf)
    h = proj.max(axis=2)  # (n, 56) support value
    ua = np.einsum("nck,nck->nc", u, a2)
    edge = valid2 & (ua >= h - 1e-9)  # all points on the inner side of the line ab
    inside = np.where(edge, h - np.einsum("nck,nk->nc", u, z), np.inf).min(axis=1)  # (n,)
    ab = b2 - a2
    L2 = np.einsum("nck,nck->nc", ab, ab)
    t = np.clip(np.einsum("nck,nck->nc", z[:, None, :] - a2, ab) / np.where(L2 > 0, L2, 1.0),
                0.0, 1.0)
    d = a2 + t[..., None] * ab - z[:, None, :]
    dist = np.where(edge, np.hypot(d[..., 0], d[..., 1]), np.inf).min(axis=1)
    out = np.where(inside >= 0.0, inside, -dist)
    has_area = edge.sum(axis=1) >= 3
    return np.where(has_area & np.isfinite(z).all(axis=1), out, np.nan)


def fill_row(row: np.ndarray, s: State, ref: Reference, tau: np.ndarray, nsat: int, ep: int,
             phase: str, perm: np.ndarray, signals: tuple, ref0: Reference | None = None,
             p_d: np.ndarray | None = None, t_plan: float = 0.0) -> None:
    """Raw values of one step; the balance columns are derived per batch by the writer.
    The numpy form of :func:`bipedrl.experiment.run._record_step` (which the loop calls).
    ``signals`` = (R̂, v, σ); ``ref0``: the nominal reference when ``ref`` is a q_ref (its
    modification q_ref − q0 is recorded); ``p_d`` q_ref's desired ZMP (None: nan);
    ``t_plan`` the plan's time."""
    row[_BASE_T] = s.t
    row[COL["episode"]] = ep
    row[COL["phase"]] = PHASES.index(phase)
    row[COL["support"]] = SUPPORTS.index(s.support)
    row[_B: _B + 3] = s.base_pos  # the writer derives the COM and /tf from pose + joints
    row[_B + 3: _B + 7] = s.base_quat
    fz = s.sole_forces.sum(axis=1)
    row[COL["fz_left"]] = fz[0]
    row[COL["fz_right"]] = fz[1]
    row[_F0: _F0 + 8] = s.sole_forces.ravel()
    row[COL["n_saturated"]] = nsat
    row[COL["R_hat"]: COL["sigma"] + 1] = signals
    e, ed = s.q - ref.q0, s.dq - ref.dq0
    row[_DQ: _DQ + 54: 3] = e[perm]
    row[_DQ + 1: _DQ + 54: 3] = ed[perm]
    row[_DQ + 2: _DQ + 54: 3] = tau[perm]
    row[_Q: _Q + 36: 2] = s.q
    row[_Q + 1: _Q + 36: 2] = s.dq
    row[COL["zmp0_x"]: COL["zmp0_y"] + 1] = ref.zmp0
    row[_C0: _C0 + 16] = s.corner_points[:, :, :2].ravel()
    row[_FW:_FW + 6] = s.corner_forces.sum(axis=1).ravel()  # F of each foot (Fig. 13)
    if ref0 is not None:
        row[_QMOD:_QMOD + 18] = (ref.q0 - ref0.q0)[perm]
    row[COL["zmpd_x"]: COL["zmpd_y"] + 1] = np.nan if p_d is None else p_d
    row[COL["t_plan"]] = t_plan


def centre_of_pressure(F: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(2,) centre of pressure of corner forces F (4,) N at corner points P (4, ≥2), m."""
    return (F[:, None] * P[:, :2]).sum(axis=0) / F.sum()


def tilt(R: np.ndarray) -> tuple[float, float]:
    """(roll about x, pitch about y) of a rotation matrix (Z-Y-X angles), rad."""
    return math.atan2(R[2, 1], R[2, 2]), -math.asin(max(-1.0, min(1.0, R[2, 0])))


def leg_angles(params, hip: np.ndarray, R_pelvis: np.ndarray, p_pelvis: np.ndarray,
               ankle: np.ndarray, R_foot: np.ndarray) -> np.ndarray:
    """(6,) leg joint angles placing the foot frame (ankle-roll axis) at ``ankle`` with the
    orientation ``R_foot`` (world) under a pelvis at (``p_pelvis``, ``R_pelvis``): the analytic
    IK of the foot parallel to the pelvis, then the foot's tilt relative to the pelvis added at
    the ankle pitch and roll (the position exact, the orientation first order in the tilt and
    the hip roll: tested against the forward kinematics)."""
    foot = R_pelvis.T @ (ankle - p_pelvis)
    roll, pitch = tilt(R_pelvis.T @ R_foot)
    # the ankle pitch axis sits L3 above the foot frame (the ankle link): turning it by
    # ``pitch`` swings the foot frame by (R_y(pitch) − I) [0, 0, −L3] in the hip-roll frame,
    # so the parallel-foot IK is aimed that much the other way (two passes: hip roll moves)
    link = np.array([0.0, 0.0, -params.links["ankle"].length])
    cp, sp = math.cos(pitch), math.sin(pitch)
    swing = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]) @ link - link
    target = foot
    for _ in range(2):
        q = leg_ik(params, hip[None], target[None])[0]
        c, s = math.cos(q[0]), math.sin(q[0])
        target = foot - np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ swing
    q = leg_ik(params, hip[None], target[None])[0]
    q[4] += pitch
    q[5] += roll
    return q


def cop_gains(qr: FootholdQRef, single: bool) -> tuple[np.ndarray, float]:
    """(k_cop (2,), k_dcm) of this step: the own loop is off in single support while P2 takes
    it (as ``footholds_step`` chooses them)."""
    c = qr.cfg
    off = qr._own_off() and single
    return (np.zeros(2) if off else np.asarray(c.k_cop, float),
            c.k_dcm_single if single else c.k_dcm_double)


def ankle_loop(qr: FootholdQRef, state: State, k: int, single: bool) -> None:
    """One step of the compiled ankle CoP loop (:func:`~bipedrl.control.qref.cop.ankle_cop_loop`)
    on ``qr.ankle`` with this step's gains."""
    gains, k_dcm = cop_gains(qr, single)
    ankle_cop_loop(state.sole_forces, state.corner_points, qr.gait.sole_forces0[k], qr.contact,
                   qr.xi_err, gains, k_dcm, qr._kernel_record(), qr.ankle)


def cop_control(qr: FootholdQRef, state: State, k: int, single: bool) -> None:
    """:meth:`FootholdQRef._cop_control` (:func:`bipedrl.control.qref.cop.ankle_cop_loop`) in
    numpy, on ``qr.ankle``."""
    c, dt = qr.cfg, qr.dt
    gains, k_dcm = cop_gains(qr, single)
    for i in (0, 1):
        F = state.sole_forces[i]
        if qr.contact[i] and F.sum() > c.touchdown_force:
            P = state.corner_points[i]
            F0 = qr.gait.sole_forces0[k, i]
            cop0 = centre_of_pressure(F0, P) if F0.sum() > 1.0 else P[:, :2].mean(axis=0)
            lo = P[:, :2].min(axis=0) + c.cop_margin
            hi = P[:, :2].max(axis=0) - c.cop_margin
            p_d = np.clip(cop0 + k_dcm * qr.xi_err, lo, hi)
            e = p_d - centre_of_pressure(F, P)
            # x: toe down (ankle pitch +) moves the CoP forward; y: ankle roll + moves it −y
            qr.ankle[i] += dt * (gains * e * np.array([1.0, -1.0]) - qr.ankle[i] / c.tau_ankle)
        else:
            qr.ankle[i] -= dt * qr.ankle[i] / c.tau_ankle_swing
    np.clip(qr.ankle, -c.ankle_max, c.ankle_max, out=qr.ankle)


class NumpyFootholdQRef(FootholdQRef):
    """:class:`~bipedrl.control.qref.FootholdQRef` with its step in numpy: the readable form of
    ``bipedrl.control.qref.kernel.footholds_step``, which runs it to the bit (tested)."""

    def reset_episode(self) -> None:
        super().reset_episode()
        self.hold_p = None  # type: ignore[assignment]
        self.pelvis_err = None  # type: ignore[assignment]
        self._mod_prev = None  # type: ignore[assignment]
        self._dq_dz = np.zeros((2, 6))  # ∂q_leg/∂z of each leg's pelvis target (leg_damper)

    def _deflection(self, forces: np.ndarray) -> float:
        """Mean static deflection of a sole's four pads, m (:func:`.contacts.pad_sink` in
        Python floats)."""
        k, t = self.cfg.pad_k, self.cfg.pad_thickness
        d = 0.0
        for f in forces:
            f = max(float(f), 0.0)
            d += f / (k + f / t)
        return d / len(forces)

    def _contacts(self, state: State, k: int, p: np.ndarray, R: np.ndarray) -> None:
        """Debounced touch-down / lift-off from the sole forces; a foot is latched where it
        touched down."""
        fz = state.foot_normal_force()
        lo = self.cfg.liftoff_swing
        for i in (0, 1):  # foot by foot: a latch reads the other foot's contact as it is then
            f = fz[i]
            if lo > 0.0 and self.contact[i] and self._swing_nom[k] == i and f < lo:
                f = 0.0  # in its nominal swing: it lifts off below liftoff_swing
            if self._phase.update_foot(i, f) and self.contact[i]:
                self._latch(i, state, p, R)
                self._late_on[i] = False
                self._swung[i] = False

    def _latch(self, i: int, state: State, p: np.ndarray, R: np.ndarray) -> None:
        assert self.hold_p is not None
        self.hold_p[i] = p[i]
        # the ground's orientation: the other foot's, where it stands (a foot is not yet flat
        # when it is latched, 3 ms after first contact), else the measured
        self.hold_R[i] = self.hold_R[1 - i] if self.contact[1 - i] else R[i]
        self.hold_delta[i] = self._deflection(state.sole_forces[i])

    def _reland(self, k: int) -> None:
        """``reland_load``: a foot the plan loads in double support (nominal load above it, not
        falling) that has lost its contact since it landed is sent back down: marked as past
        its swing, so this step's target is a descent along the ground normal until it lands
        (and is latched there)."""
        if self._swing_nom[k] != -1:
            return
        F0, F0_prev = self._F0_sum[k], self._F0_sum[max(k - 1, 0)]
        loads = (F0 > self.cfg.reland_load) & (F0 >= F0_prev) & ~self._swung
        self._swung |= loads & ~self.contact

    def _ground_z(self, i: int, xy: np.ndarray) -> float:
        """Height at ``xy`` of the plane of held foot i (through its held sole, normal the held
        sole's z), m (the plan's ground is z = 0)."""
        assert self.hold_p is not None
        p, n = self.hold_p[i], self.hold_R[i][:, 2]
        return float(p[2] - (n[0] * (xy[0] - p[0]) + n[1] * (xy[1] - p[1])) / n[2])

    def _measured_dcm(self) -> np.ndarray:
        m = self.model
        pin.centerOfMass(m.model, self._data, m.q_pin, m.v_pin, False)
        return self._data.com[0][:2] + self._data.vcom[0][:2] / self.omega

    # --- the step -----------------------------------------------------------------------
    def reference(self, state: State, ref: Reference) -> Reference:
        """q_ref, q̇_ref, q̈_ref (a :class:`~bipedrl.state.Reference` with 0_zmp at the
        footholds) in place of q0, q̇0, q̈0 of ``ref`` at this step."""
        c, g, dt = self.cfg, self.gait, self.dt
        n = len(g.t)
        k = min(int(round(state.t / dt)) if not c.clock.on else self._k_plan, n - 1)
        kk = min(k, n - 2)
        first = self.hold_p is None
        p_meas, R_meas = self.soles()
        if first:  # the contacts as the sensors say (the half-step starts in single support)
            self._phase.reset(state.foot_normal_force() > c.touchdown_force)
            self.hold_p = p_meas.copy()
            self.hold_R = R_meas.copy()
            self.hold_delta = np.array([self._deflection(state.sole_forces[i]) for i in (0, 1)])
            self.sole_f = p_meas.copy()
        assert self.hold_p is not None
        self.sole_f += (dt / c.tau_sole) * (p_meas - self.sole_f)
        self._contacts(state, k, p_meas, R_meas)
        if c.reland_load > 0.0:
            self._reland(k)
        self.pelvis_drop = self._drop_at(state.t)
        r = self._step_numpy(state, ref, k, kk, first)
        if c.leg_damper > 0.0:
            self._leg_yield(state, k, first)
            g = self._dq_dz
            r.q0[:12] += (g * self.yield_s[1:3, None]).ravel()
            r.dq0[:12] += (g * self.yield_s[3:5, None]).ravel()
        if c.swing_qdd:
            self._swing_feedforward(r, first, int(self._swing_nom[k]))
        if c.leg_damper > 0.0:
            qdd = np.array(r.ddq0, float)
            qdd[:12] += (self._dq_dz * self.yield_s[5:7, None]).ravel()
            r.ddq0 = qdd
        self._reach_update(state.t)
        return r

    def _leg_yield(self, state: State, k: int, first: bool) -> None:
        """``leg_damper`` (:mod:`bipedrl.control.qref.compliance`): each leg lengthens at
        Δż_i = −(F_i − w_i F̄) / c − Δz_i / τ_leak, w_i the plan's share of foot i, F̄ the
        low-passed summed sole force; Δz̈_i the low-passed difference of Δż_i."""
        c, dt, ys = self.cfg, self.dt, self.yield_s
        F = state.sole_forces
        f = [((F[i, 0] + F[i, 1]) + F[i, 2]) + F[i, 3] for i in (0, 1)]
        fs = f[0] + f[1]
        if first:
            ys[0] = fs
        ys[0] += (dt / c.leg_damper_tau) * (fs - ys[0])
        F0 = self._F0_sum[k]
        den = max(F0[0] + F0[1], 1e-9)
        beta = dt / (c.swing_qdd_filter + dt)
        for i in (0, 1):
            v = -(f[i] - (F0[i] / den) * ys[0]) / c.leg_damper - ys[1 + i] / c.leg_damper_leak
            a = 0.0 if first else (v - ys[3 + i]) / dt
            ys[5 + i] += beta * (a - ys[5 + i])
            ys[3 + i] = v
            ys[1 + i] += dt * v

    def _swing_feedforward(self, r: Reference, first: bool, swing_nom: int) -> None:
        """``swing_qdd``: the swing leg's q̈_ref gets d/dt of the low-passed d/dt (q_ref − q0):
        the leg whose foot is in the air *and* in its nominal swing (``swing_nom``: 0 left,
        1 right, -1 none; a foot that lost its contact while standing on a 3° lateral slope
        took the feed-forward and struck at 1.7 kN)."""
        c, dt = self.cfg, self.dt
        beta = dt / (c.swing_qdd_filter + dt)
        raw = np.zeros(18) if first else (self._qd_mod - self._qd_mod_prev) / dt
        self._qd_mod_prev[:] = self._qd_mod
        self._qdd_mod += beta * (raw - self._qdd_mod)
        settle = int(round(c.swing_qdd_settle / dt))
        qdd = None
        for i in (0, 1):
            self._swing_age[i] = 0 if self.contact[i] else self._swing_age[i] + 1
            if self._swing_age[i] > settle and not self._late_on[i] and swing_nom == i:
                if qdd is None:
                    qdd = np.array(r.ddq0, float)
                qdd[LEG_SLICES[i]] += self._qdd_mod[LEG_SLICES[i]]
        if qdd is not None:
            r.ddq0 = qdd

    def _step_numpy(self, state: State, ref: Reference, k: int, kk: int,
                    first: bool) -> Reference:
        """The step after the contacts in numpy: the readable form (and the first step, which
        also takes the start pose); :meth:`_step_compiled` is the same step compiled."""
        c, g, dt = self.cfg, self.gait, self.dt
        assert self.hold_p is not None
        fp = g.foot_pos[k]  # (2, 3) nominal soles (flat ground)
        # the nominal motion follows the held feet (by the nominal share of the load)
        if self.contact.all():
            wl = float(g.left_weight[k])
            w = np.array([wl, 1.0 - wl])
        else:
            w = np.array([1.0, 0.0]) if self.contact[0] else np.array([0.0, 1.0])
        target = w @ (self.hold_p - fp)
        # height: the ground under the pelvis (each held foot's plane, by the same share), so
        # that on a slope the body rises with the ground under it, not in double support only
        # (the share moved it 22 mm in 0.15 s there and the robot left the ground)
        xy = g.base_pos[k, :2] + target[:2]
        target[2] = sum(w[i] * self._ground_z(i, xy) for i in (0, 1) if w[i] > 0.0)
        if first:
            self.offset = target.copy()
        self.offset += (dt / c.tau_foothold) * (target - self.offset)
        off = self.offset
        # DCM error against the plan at the footholds (gravity-consistent: the plan's COM over
        # its ZMP, moved with the feet)
        xi0 = g.com[kk, :2] + off[:2] + (g.com[kk + 1, :2] - g.com[kk, :2]) / (dt * self.omega)
        self.xi_err = self._measured_dcm() - xi0
        self.zmp0 = np.asarray(g.zmp_model[k], float) + off[:2]
        single = int(self.contact.sum()) == 1
        k_dcm = c.k_dcm_single if single else c.k_dcm_double
        self.p_d = self.zmp0 + k_dcm * self.xi_err
        # pelvis target: the nominal at the footholds, upright, the start pose blended in
        p_pel = g.base_pos[k] + off
        R_pel = self._R_base[k]
        if first:
            R0 = quat_matrix(state.base_quat)
            self._start = (state.base_pos - p_pel, pin.log3(R_pel.T @ R0))
        if self._start is not None:
            a = math.exp(-state.t / c.tau_start)
            p_pel = p_pel + a * self._start[0]
            R_pel = R_pel @ pin.exp3(a * self._start[1])
        p_pel[2] -= self.pelvis_drop  # reach_ratio: lowered for the measured ground
        R_base = quat_matrix(state.base_quat)
        q = np.array(ref.q0, float)
        p_swing = p_pel
        if c.swing_pelvis_tau > 0.0:
            e = state.base_pos - p_pel
            if self.pelvis_err is None:
                self.pelvis_err = e.copy()
            if not (self._late_on[0] or self._late_on[1]):  # frozen in a late descent
                self.pelvis_err += (dt / c.swing_pelvis_tau) * (e - self.pelvis_err)
            p_swing = p_pel + self.pelvis_err
        for i in (0, 1):
            if self.contact[i]:
                self.step_adj[i] = 0.0
                p_t, R_t = self.hold_p[i].copy(), self.hold_R[i]
                n_i = R_t[:, 2]
                # lowered by the pad's sink under the nominal load
                p_t -= (self._deflection(g.sole_forces0[k, i]) - self.hold_delta[i]) * n_i
                p_t += self.p3_dz[i] * n_i  # P3 (eq. 11–14) as a displacement
                p_pelvis, R_pelvis = p_pel, R_pel
            else:  # hung from the measured pelvis orientation
                p_t, R_t = self._swing_target(i, k, state)
                p_pelvis, R_pelvis = p_swing, R_base
            ankle = p_t + self.ankle_h * R_t[:, 2]
            self._dq_dz[i] = 0.0
            if leg_kernel(self.hips[i], R_pelvis, np.asarray(p_pelvis, float), ankle, R_t,
                          self._L[0], self._L[1], self._L[2], self._leg):
                q[LEG_SLICES[i]] = self._leg
                p_h = np.array(p_pelvis, float)
                p_h[2] += 1e-5  # leg_damper: the leg for its pelvis target raised by 10 µm
                leg_h = np.empty(6)
                if c.leg_damper > 0.0 and leg_kernel(self.hips[i], R_pelvis, p_h, ankle, R_t,
                                                     self._L[0], self._L[1], self._L[2], leg_h):
                    self._dq_dz[i] = (leg_h - self._leg) / 1e-5
            # (unreachable: the leg stays on its nominal angles this step)
        self._cop_control(state, k, single)
        q[list(ANKLE_PITCH)] += self.ankle[:, 0]
        q[list(ANKLE_ROLL)] += self.ankle[:, 1]
        # q̇_ref = q̇0 + d/dt (q_ref − q0), low-passed with qd_filter (2 ms: with 10 ms the lag
        # let the plan's joint rates through at the end of a swing); q̈_ref = q̈0
        mod = q - ref.q0
        qd = np.array(ref.dq0, float)
        if self._mod_prev is not None:
            beta = dt / (c.qd_filter + dt)
            self._qd_mod += beta * ((mod - self._mod_prev) / dt - self._qd_mod)
        self._mod_prev = mod
        qd += self._qd_mod
        qdd = ref.ddq0
        return Reference(q0=q, dq0=qd, ddq0=qdd, zmp0=self.zmp0,
                         sole_forces0=ref.sole_forces0, support=ref.support,
                         F0_landing=ref.F0_landing)

    def _swing_target(self, i: int, k: int, state: State) -> tuple[np.ndarray, np.ndarray]:
        """The swing sole's pose (:func:`.targets.swing_target` in numpy)."""
        g, c = self.gait, self.cfg
        j = 1 - i
        Rg = self.hold_R[j]  # the support sole lies on the ground
        fp = g.foot_pos[k]
        Rj = self._R_feet[k, j]
        rel = Rj.T @ (fp[i] - fp[j])  # in the nominal support sole's frame
        R_rel = Rj.T @ self._R_feet[k, i]
        ground = self.sole_f[j] + self._deflection(state.sole_forces[j]) * Rg[:, 2]
        p = ground + Rg @ rel
        R = Rg @ R_rel
        if self._swing_nom[k] == i:
            self._swung[i] = True
            if c.capture.on:
                p = p + self._capture_shift(i, k, Rg)
        elif self._swung[i]:  # its nominal swing is over: descend until it lands
            if not self._late_on[i]:
                self._late_on[i] = True
                self._late_p[i] = p
                if c.capture.on:  # from the capture step's last place
                    a = self.step_adj[i]
                    self._late_p[i] = p + (a[0] * Rg[:, 0] + a[1] * Rg[:, 1])
                self.descent[i] = 0.0
            self.descent[i] += c.descent_speed * self.dt
            p = self._late_p[i] - self.descent[i] * Rg[:, 2]
        return p, R

    def _capture_shift(self, i: int, k: int, Rg: np.ndarray) -> np.ndarray:
        """The capture step's move of swing foot i's target (:func:`.targets.capture_shift`
        in Python floats): the DCM error in the support's ground frame beyond ``ankle_reach``,
        grown by e^{ω T} to the nominal touch-down, bounded, rate-limited, low-passed, weighted
        by the swing's progress."""
        cap, dt = self.cfg.capture, self.dt
        j = 1 - i
        lo, td = int(self._swing_lo[k]), int(self._swing_td[k])
        kt = min(td, len(self._swing_nom) - 1)
        grow = math.exp(self.omega * ((td - k) * dt))
        e = [float(x) for x in self.xi_err]
        ex = float(Rg[0, 0]) * e[0] + float(Rg[1, 0]) * e[1]
        ey = float(Rg[0, 1]) * e[0] + float(Rg[1, 1]) * e[1]

        def beyond(x: float, reach: float) -> float:
            return x - reach if x > reach else (x + reach if x < -reach else 0.0)

        dx = cap.gain * (grow * beyond(ex, cap.ankle_reach[0]))
        dy = cap.gain * (grow * beyond(ey, cap.ankle_reach[1]))
        dx = min(cap.max_dx, max(-cap.max_dx, dx))
        dy = min(cap.max_dy, max(-cap.max_dy, dy))
        Rj, fp = self._R_feet[kt, j], self.gait.foot_pos[kt]
        d = [float(fp[i, r]) - float(fp[j, r]) for r in range(3)]
        rel_y = (float(Rj[0, 1]) * d[0] + float(Rj[1, 1]) * d[1]) + float(Rj[2, 1]) * d[2]
        side = 1.0 if rel_y >= 0.0 else -1.0
        width = min(cap.min_width, side * rel_y)
        if side * (rel_y + dy) < width:
            dy = side * width - rel_y
        s = (k - lo) / (td - lo)
        a = self.step_adj[i]
        if s < cap.freeze:
            v = cap.speed * dt
            a[2] += min(v, max(-v, dx - a[2]))
            a[3] += min(v, max(-v, dy - a[3]))
        b = dt / cap.tau
        a[0] += b * (a[2] - a[0])
        a[1] += b * (a[3] - a[1])
        w = s * s * (3.0 - 2.0 * s)
        return np.array([w * (a[0] * Rg[r, 0] + a[1] * Rg[r, 1]) for r in range(3)])

    def _cop_control(self, state: State, k: int, single: bool) -> None:
        ankle_loop(self, state, k, single)


def pad_forces_vectorised(
    p: np.ndarray,
    v: np.ndarray,
    R_gw: np.ndarray,
    params: FootpadParams,
    st: PadState,
    dt: float = 1e-3,
    level: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`bipedrl.sim.footpad.pad_forces` (its arguments, result and law) in numpy, all
    8 corners at once: the readable form its compiled loop is checked against."""
    P = params
    Rn = R_gw * _FLIP  # (3, 3) ground frame with its z axis into the ground
    pg = p.reshape(8, 3) @ Rn  # (8, 3) ground-frame (x, y) and penetration δ = −n·p
    vg = v.reshape(8, 3) @ Rn  # (8, 3) ground-frame (ẋ, ẏ) and δ̇
    pen = pg[:, 2] if level is None else pg[:, 2] + np.asarray(level, float).reshape(8)
    d = np.maximum(pen, 0.0)  # (8,) δ = ℓ − n·p, 0 out of contact
    ddelta = vg[:, 2]  # (8,) δ̇
    contact = d > 0.0  # (8,)

    # Vertical unit: stiffening spring + Hunt–Crossley + linear damper + Maxwell arm.
    den = np.minimum(d, _KNEE * P.thickness)
    den *= -1.0 / P.thickness
    den += 1.0  # 1 − min(δ, 0.9 t)/t
    fs = P.k * d
    fs /= den  # k·δ/(1 − δ/t), linear with slope 10 k past 0.9 t
    a = math.exp(-dt / P.tau_m)
    b = P.tau_m * (1.0 - a)
    e = st.e_m.reshape(8) * a
    e += b * ddelta  # Maxwell arm, exact over dt for constant δ̇
    e *= contact  # relaxed out of contact
    c = P.lam * d
    c += P.c0
    c *= ddelta
    fs += c
    fs += P.k_m * e
    fn = np.maximum(fs, 0.0)  # (8,) never pulling
    fn *= contact

    # Horizontal units: spring to the anchor + damper, capped by Coulomb friction.
    s = pg[:, :2]  # (8, 2)
    # A corner that touched down this step is anchored where it touched.
    anchor = np.where(st.in_contact.reshape(8, 1), st.anchor.reshape(8, 2), s)  # (8, 2)
    ft = anchor - s
    ft -= (P.d_t / P.k_t) * vg[:, :2]
    ft *= P.k_t  # (8, 2) trial force k_t·(a − s) − d_t·ṡ
    mag = np.hypot(ft[:, 0], ft[:, 1])  # (8,)
    cap = P.mu * fn
    stuck = mag <= cap
    stuck &= contact
    # scale = 1 when stuck, cap/|f| when slipping (cap = 0 out of contact).
    mag += 1e-12
    ft *= np.minimum(cap / mag, 1.0)[:, None]
    # Slip: move the anchor so the spring alone gives the capped force (a = s + f_t/k_t).
    anchor = np.where(stuck[:, None], anchor, s + ft * (1.0 / P.k_t))

    fg = np.empty((8, 3))
    fg[:, :2] = ft
    fg[:, 2] = fn
    st.anchor = anchor.reshape(2, 4, 2)
    st.stuck = stuck.reshape(2, 4)
    st.in_contact = contact.reshape(2, 4)
    st.e_m = e.reshape(2, 4)
    st.delta = d.reshape(2, 4)
    return (fg @ R_gw.T).reshape(2, 4, 3), fn.reshape(2, 4)


def corner_kinematics_reference(kin: np.ndarray, quat: np.ndarray, corners: np.ndarray
                                ) -> tuple[np.ndarray, np.ndarray]:
    """Corner positions and velocities (2, 4, 3), world: p = o + R r, v = v_com + ω × (p − c).

    kin (8, 3): rows [o_l, o_r, c_l, c_r, v_l, v_r, ω_l, ω_r] (link frame origins, link COMs,
    COM velocities, angular velocities, world); quat (2, 4) link orientations (x, y, z, w);
    corners (4, 3) the corners in the foot frame. The numpy form of :func:`_corner_kernel`.
    """
    R = quat_to_matrix(quat)  # (2, 3, 3) foot -> world
    p = kin[0:2, None, :] + corners @ R.transpose(0, 2, 1)
    v = kin[4:6, None, :] + np.cross(kin[6:8, None, :], p - kin[2:4, None, :])
    return p, v


def residual_offsets(o, u, beta, dt, q0, dq0, p_d):
    """:func:`bipedrl.control.residual._offsets_kernel` in numpy: one step of the low-pass on
    ``o`` (6,) in place, and (q_ref, q̇_ref, p_d) with the offsets (new arrays)."""
    from bipedrl.control.residual import ANKLES

    o_prev = o.copy()
    o += beta * (u - o)
    do = (o - o_prev) / dt
    q, qd = np.array(q0, float), np.array(dq0, float)
    q[list(ANKLES)] += o[2:]
    qd[list(ANKLES)] += do[2:]
    return q, qd, p_d + o[:2]


def classify(contact: np.ndarray) -> str:
    left, right = bool(contact[0]), bool(contact[1])
    if left and right:
        return "double"
    if left:
        return "left"
    if right:
        return "right"
    return "none"


def foot_cop(F: np.ndarray, sensor_xy: np.ndarray) -> np.ndarray:
    """(2,) centre of pressure of one sole in its own frame, m: Σ F_i·(x_i, y_i) / Σ F_i.

    F: (4,) sensor forces, N; sensor_xy: (4, 2) (or (4, 3)) sensor positions, m. nan if ΣF ≤ 0.
    """
    F = np.asarray(F, dtype=float)
    xy = np.asarray(sensor_xy, dtype=float)[:, :2]
    s = F.sum()
    if s <= _EPS_F:
        return np.full(2, np.nan)
    return (F @ xy) / s


def moment_deviation(sole_forces: np.ndarray, corner_points: np.ndarray,
                     zmp0: np.ndarray) -> np.ndarray:
    """ΔM (2,) N·m: moment of the measured sole forces (2, 4) at the corners (2, 4, 3) about
    the nominal ZMP 0_zmp (2,), about +x and +y (the nominal moment there is zero by
    definition of 0_zmp): ΔM_x = Σ F_i (y_i − y0), ΔM_y = −Σ F_i (x_i − x0)."""
    f = sole_forces.reshape(-1)  # (8,)
    r = corner_points.reshape(-1, 3)[:, :2] - zmp0  # (8, 2)
    return np.array([f @ r[:, 1], -(f @ r[:, 0])])


def support_polygon(corner_points: np.ndarray, in_contact: np.ndarray) -> np.ndarray:
    """(m, 2) support polygon: hull of the world (x, y) of the corners in contact.

    corner_points: (2, 4, 3) or (2, 4, 2) world corner positions, m; in_contact: (2, 4) bool
    per corner or (2,) per foot. Empty (0, 2) when nothing touches.
    """
    P = np.asarray(corner_points, dtype=float)[..., :2].reshape(-1, 2)  # (8, 2)
    c = np.asarray(in_contact, dtype=bool)
    if c.ndim == 1:
        c = np.repeat(c[:, None], P.shape[0] // c.shape[0], axis=1)
    P = P[c.reshape(-1)]
    if len(P) == 0:
        return np.zeros((0, 2))
    return convex_hull(P)


def in_zone(point: np.ndarray, polygon: np.ndarray, margin: float) -> bool:
    """True when ``point`` lies inside ``polygon`` shrunk inwards by ``margin`` (m)."""
    d = signed_distance(point, polygon)
    return bool(np.isfinite(d) and d >= margin)


def zone_level(point: np.ndarray, polygon: np.ndarray, zones: SafetyZones) -> int:
    """Innermost zone holding the point: 0 (Z0), 1 (Z1), 2 (Z2), 3 (inside the polygon but
    outside Z2), 4 (outside the support polygon, or no ZMP)."""
    d = signed_distance(point, polygon)
    if not np.isfinite(d):
        return 4
    for i, m in enumerate(zones.margins()):
        if d >= m:
            return i
    return 3 if d >= 0.0 else 4


def ground_moment_change(tau: np.ndarray, mode: Mode, support: str) -> np.ndarray:
    """(2,) quasi-static change of the ground-reaction moment produced by torques τ (18,).

    The adjoint of the sign convention above: for τ = distribute(P, …) it returns P.
    """
    D = distribution_matrix(mode, support)
    signs = np.sign(D)  # (18, 2) −1 leg, +1 waist, 0 unused
    return signs.T @ np.asarray(tau, dtype=float)


def sole_corners(foot_pos: np.ndarray, sensors: np.ndarray) -> np.ndarray:
    """(..., 4, 2) world x, y of the sole corners of flat feet at ``foot_pos`` (..., 3)."""
    return foot_pos[..., None, :2] + sensors[:, :2]


def read_config_yaml(path: str | Path) -> str:
    """The resolved config stored in the file's metadata."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        for md in make_reader(f).iter_metadata():
            if md.name == "config":
                return md.metadata["yaml"]
    raise KeyError(f"{path}: no 'config' metadata")


def standing_pelvis_height(params: RobotParams) -> float:
    """Height of the pelvis frame above the sole at q = 0, m."""
    L, g = params.links, params.geometry
    return float(
        g.ankle_height + L["ankle"].length + L["shin"].length + L["thigh"].length
        + L["lower_trunk"].length / 2
    )


def spring_force(params: FootpadParams, delta: np.ndarray) -> np.ndarray:
    """Stiffening vertical spring F_s(δ) = k·δ / (1 − min(δ, 0.9 t)/t), N; 0 for δ ≤ 0.

    Past 0.9 t the law is the straight line F = 10 k·δ (continuous, monotone), a guard for a
    discrete step that overshoots: the sole bottoms through only above 10·k·t per corner.
    """
    t = params.thickness
    d = np.maximum(delta, 0.0)
    return params.k * d / (1.0 - np.minimum(d, _KNEE * t) / t)
