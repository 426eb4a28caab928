"""numpy reference forms of bipedrl's compiled kernels (:mod:`bipedrl.jit`): the readable
law each kernel implements, which only the tests call (they check the kernel against it).

* :func:`p1_torques` — P1 of eq. 3 (``bipedrl.control.tracking._p1_kernel``);
* :func:`garic_learn`, :func:`garic_act` — the GARIC learner's TD(λ) step and ASN
  (``bipedrl.control.compensator.kernels.td_update``, ``act``);
* :func:`signed_distance_batch` — the ZMP's signed distance to the support polygon
  (``bipedrl.balance.polygon.signed_distance_batch``);
* :func:`fill_row` — one metrics row (``bipedrl.experiment.run._record_step``);
* :func:`cop_control` — q_ref's ankle CoP loop (``bipedrl.control.qref.cop.ankle_cop_loop``).
"""

from __future__ import annotations

import math

import numpy as np

from bipedrl.balance.polygon import _PAIRS
from bipedrl.control.compensator.anfis import eval_rules, project_centres, rule_grads
from bipedrl.control.compensator.garic import (
    GaricCompensator,
    aen_value,
    aen_value_grad,
    trace_update,
)
from bipedrl.control.qref import FootholdQRef
from bipedrl.control.qref.cop import centre_of_pressure
from bipedrl.control.tracking import ComputedTorque
from bipedrl.experiment.run import _B, _BASE_T, _C0, _DQ, _F0, _FW, _Q, _QMOD
from bipedrl.model.dynamics import N_BASE
from bipedrl.recording.columns import COL, PHASES, SUPPORTS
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
             phase: str, perm: np.ndarray, signals: tuple, ref0: Reference | None = None) -> None:
    """Raw values of one step; the balance columns are derived per batch by the writer.
    The numpy form of :func:`bipedrl.experiment.run._record_step` (which the loop calls).
    ``signals`` = (R̂, v, σ); ``ref0``: the nominal reference when ``ref`` is a q_ref (its
    modification q_ref − q0 is recorded)."""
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


def cop_control(qr: FootholdQRef, state: State, k: int, single: bool) -> None:
    """:meth:`FootholdQRef._cop_control` (:func:`bipedrl.control.qref.cop.ankle_cop_loop`) in
    numpy, on ``qr.ankle``."""
    c, dt = qr.cfg, qr.dt
    gains, k_dcm = qr.cop_gains(single)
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
