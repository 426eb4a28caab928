"""Double support at the force level: the desired ground wrench split between the feet and each
foot's share realised by a PI on that foot's wrench deviation (eq. 11–14 on both feet).

Why: in double support the compensator P2 (joint torques about the ZMP axes, eq. 9 / 10) acts
on a closed kinematic chain; measured, it chased a 100–200 mm ZMP error at the weight transfer
and threw the robot off the ground (3.9 kN). What stabilises double support is the share of the
load between the feet (the paper's P3: forces stabilised around their nominal values; the
"foot force difference control" of lipm_walking_controller). So, while the sensors say both
feet carry load:

* desired wrench of foot i about its sole centre: the nominal sensor forces F_i⁰ (Fig. 3a) of
  that foot put at the measured corners and scaled so that the two feet carry the measured
  total normal force (the body's weight and its acceleration cannot be changed by the split):
  the nominal share w_i, and each foot's nominal centre of pressure; a minimum share
  ``min_share`` for a loaded foot (a foot whose nominal share is 0 is unloaded, not pulled);
* ΔF_i = F_i − F_i,d on the axes ``axes`` (default fz, mx, my), then eq. 11–13 per foot:
  Q = K_PF ΔF + K_IF ∫ΔF dt, F_c = −∫Q dt (the constant F0 of eq. 11 is already balanced by P1,
  which subtracts the measured Ĵᵀ F: see :mod:`bipedrl.control.impact`), capped;
* P = −Σ_i Ĵ_i,jᵀ F_c,i (eq. 14 on both feet): an excess load on a foot makes that leg give way,
  a missing one presses it down.

A foot that carries nothing (below the contact threshold) gets nothing, and the integrators
restart at every entry into double support.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bipedrl.control.impact import AXES, clamp_wrench
from bipedrl.robot.urdf import foot_sole_offset
from bipedrl.state import Reference, State


@dataclass
class ForceSplitConfig:
    """Gains of the per-foot wrench PI in double support. Units SI."""

    omega_n: float = 6.0
    """Pole placement s² + k_pf s + k_if = s² + 2ζω s + ω²: ω, rad/s."""
    zeta: float = 1.0
    """ζ, 1."""
    axes: list[str] = field(default_factory=lambda: ["fz", "mx", "my"])
    """Components of ΔF fed back (among fx fy fz mx my mz)."""
    share: str = "zmp"
    """How the load is shared: ``nominal`` (the nominal sensor forces F_i⁰, scaled) or ``zmp``
    (the share that puts the ZMP at the desired ZMP of the reference, ``ref.zmp0``: with q_ref
    on, the COG–ZMP regulator's p_d), 1."""
    min_share: float = 0.05
    p2_fade: float = 0.03
    """P2 fades out over this time when both feet carry load and back in after, s."""
    """Smallest share of the total normal force asked of a loaded foot whose nominal share is
    not zero, 1."""
    contact_force: float = 50.0
    """A foot carries load above this sole-normal force, N."""
    f_max: float = 300.0
    """Cap on the force part of each foot's F_c, N."""
    m_max: float = 40.0
    """Cap on the moment part of each foot's F_c, N·m."""

    def __post_init__(self) -> None:
        if self.omega_n <= 0 or self.zeta <= 0:
            raise ValueError("ForceSplitConfig.omega_n and zeta must be > 0")
        bad = [a for a in self.axes if a not in AXES]
        if bad:
            raise ValueError(f"ForceSplitConfig.axes must be among {AXES}, got {bad}")
        if self.share not in ("nominal", "zmp"):
            raise ValueError(f"ForceSplitConfig.share={self.share!r}: valid nominal, zmp")
        if not 0.0 <= self.min_share < 0.5:
            raise ValueError("ForceSplitConfig.min_share must be in [0, 0.5)")


def zmp_shares(p_d: np.ndarray, centres: np.ndarray, min_share: float) -> np.ndarray:
    """(2,) shares [left, right] of the total normal force that put the ZMP of two feet with
    their centres of pressure at ``centres`` (2, 3) as near ``p_d`` (2,) as the segment
    between them allows: w_R = (p_d − c_L)·(c_R − c_L)/|c_R − c_L|², clipped to
    [min_share, 1 − min_share]."""
    a, b = centres[0, :2], centres[1, :2]
    d = b - a
    wR = float(np.clip((p_d - a) @ d / (d @ d), min_share, 1.0 - min_share))
    return np.array([1.0 - wR, wR])


def zmp_wrenches(state: State, p_d: np.ndarray, centres: np.ndarray,
                 min_share: float) -> np.ndarray:
    """(2, 6) desired wrench of each foot about ``centres`` (2, 3), world axes: the measured
    total normal force shared by :func:`zmp_shares`, each foot's centre of pressure at its
    centre (zero moment there)."""
    share = zmp_shares(p_d, centres, min_share)
    F = state.foot_normal_force().sum()
    out = np.zeros((2, 6))
    for i in (0, 1):
        pts = state.corner_points[i]
        n = np.cross(pts[2] - pts[0], pts[1] - pts[0])
        n /= np.linalg.norm(n)
        if n[2] < 0:
            n = -n
        out[i, :3] = share[i] * F * n
    return out


def desired_wrenches(state: State, F0: np.ndarray, centres: np.ndarray,
                     min_share: float) -> np.ndarray:
    """(2, 6) desired wrench [F; M] of each foot about ``centres`` (2, 3), world axes: the nominal
    sensor forces ``F0`` (2, 4) along the measured sole normals at the measured corners, scaled
    to the measured total normal force, each foot's share at least ``min_share`` where its
    nominal share is not zero."""
    f0 = np.maximum(np.asarray(F0, float), 0.0)
    tot0 = f0.sum()
    out = np.zeros((2, 6))
    if tot0 <= 0.0:
        return out
    share = f0.sum(axis=1) / tot0
    share = np.where(share > 0.0, np.maximum(share, min_share), 0.0)
    share /= share.sum()
    F = state.foot_normal_force().sum()
    for i in (0, 1):
        s0 = f0[i].sum()
        if s0 <= 0.0:
            continue
        pts = state.corner_points[i]  # (4, 3)
        n = np.cross(pts[2] - pts[0], pts[1] - pts[0])
        n /= np.linalg.norm(n)
        if n[2] < 0:
            n = -n
        fi = (f0[i] / s0 * share[i] * F)[:, None] * n  # (4, 3)
        out[i, :3] = fi.sum(axis=0)
        out[i, 3:] = np.cross(pts - centres[i], fi).sum(axis=0)
    return out


class ForceSplit:
    """``torques(state, ref) -> (18,)``: active while both feet carry load; call after the model
    has been updated this step."""

    def __init__(self, model, cfg: ForceSplitConfig, dt: float):
        self.model = model
        self.cfg = cfg
        self.dt = dt
        on = np.array([a in cfg.axes for a in AXES], dtype=float)
        self.kpf = 2 * cfg.zeta * cfg.omega_n * on  # s⁻¹
        self.kif = cfg.omega_n ** 2 * on  # s⁻²
        self.sole = foot_sole_offset(model.params)
        self.reset_episode()

    def reset_episode(self) -> None:
        self.active = False
        self.I_dF = np.zeros((2, 6))
        self.I_Q = np.zeros((2, 6))
        self.F_c = np.zeros((2, 6))
        self.dF = np.zeros((2, 6))

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        c = self.cfg
        loaded = state.foot_normal_force() > c.contact_force
        if not loaded.all():
            self.active = False
            self.F_c[:] = 0.0
            return np.zeros(18)
        if not self.active:
            self.active = True
            self.I_dF[:] = 0.0
            self.I_Q[:] = 0.0
        m = self.model
        centres = state.corner_points.mean(axis=1)  # (2, 3) sole centres, world
        if c.share == "zmp":
            Fd = zmp_wrenches(state, ref.zmp0, centres, c.min_share)
        else:
            Fd = desired_wrenches(state, ref.sole_forces0, centres, c.min_share)
        tau = np.zeros(18)
        for i in (0, 1):
            f = state.corner_forces[i]
            r = state.corner_points[i] - centres[i]
            F = np.concatenate([f.sum(axis=0), np.cross(r, f).sum(axis=0)])
            if c.share == "nominal" and not np.any(ref.sole_forces0[i] > 0.0):
                Fd[i] = 0.0  # nominally unloaded: nothing asked, nothing given
                self.I_dF[i] = 0.0
                self.I_Q[i] = 0.0
                continue
            self.dF[i] = F - Fd[i]  # ΔF = F − F_d (eq. 11)
            self.I_dF[i] += self.dF[i] * self.dt
            Q = self.kpf * self.dF[i] + self.kif * self.I_dF[i]  # eq. 13
            self.I_Q[i] += Q * self.dt
            Fc = -self.I_Q[i]  # eq. 11 without F0 (the docstring)
            self.F_c[i] = clamp_wrench(Fc, c.f_max, c.m_max)
            fo, mo = self.F_c[i][:3], self.F_c[i][3:]
            o_to_c = centres[i] - m.foot_pos[i]  # sole centre − foot origin, world
            at_foot = np.concatenate([fo, mo + np.cross(o_to_c, fo)])
            tau -= m.J_feet[i][:, 6:].T @ at_foot  # eq. 14: P̂ = −Ĵ_jᵀ F_c
        return tau


__all__ = ["ForceSplit", "ForceSplitConfig", "desired_wrenches"]
