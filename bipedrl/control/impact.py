"""P3: the impact-force controller at the landing foot (Sect. 4.3, eq. 11–14), switched by K.

Eq. 11–14 as printed::

    F_c = F0 − ∫₀ᵗ Q(ΔF) dt,   ΔF = F − F0,   Q(ΔF) = K_PF ΔF + K_IF ∫₀ᵗ ΔF dt,
    P̂3 = −Ĵᵀ(q, x_cf) F_c,

F, F0 (6,) the measured and nominal ground wrench [F; M] of the landing foot; per axis the
characteristic polynomial f_j(s) = s² + k_pf s + k_if (gains by pole placement: k_pf = 2ζω,
k_if = ω²).

FORM DECISION. Our P1 (eq. 3) already subtracts Ĵᵀ F with the *measured* sole forces of this
step, which makes the leg transparent to the contact force: the joints follow q̈_cmd whatever
the pad pushes, and the whole impact goes into the pad. The constant part F0 of eq. 11 would
subtract the nominal reaction a second time (a leg pushing the foot into the ground with F0 on
top of what P1 already balances), so P3 here is the deviation part only:

    F_c = −∫₀ᵗ Q(ΔF) dt,    P̂3 = −Ĵ_jᵀ F_c = Ĵ_jᵀ ∫ Q dt,

i.e. an excess ground reaction (ΔF_z > 0) adds joint torques equivalent to a generalized force
on the foot along ΔF — the leg gives way (active compliance, the role of the leg muscles the
paper describes) — and a missing one (ΔF_z < 0, the foot landing late) presses it down. The
wrench is taken about the sole origin (where the gait's F0 is given) and applied through the
foot's Jacobian at the ankle-roll frame (the moment transferred there). Ĵ_j: the 18 joint
columns of the foot Jacobian, so only the landing leg's joints act.

Switch K: from a foot's measured touch-down (the sole sensors, rising through the support
detector's threshold) for ``window`` s, on that foot, ramping from 1 to 0 over the last
``fade`` of the window; the integrators restart at each touch-down, not at a rebound inside
the window. A step of K back to 0 was measured to throw the foot: P1 then pulls it back onto
its nominal path at once, and it lands a second time harder. The correction is capped
(``f_max``, ``m_max``) so a wrong model cannot throw the leg. Joint tracking (P1) resists the
deflection with its own stiffness: the conflict of Sect. 4.4, which a modified reference
q_ref would resolve (not built).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from bipedrl.state import Reference, State

if TYPE_CHECKING:
    from bipedrl.model.dynamics import RobotModel

AXES = ("fx", "fy", "fz", "mx", "my", "mz")


@dataclass
class ImpactConfig:
    """P3, the impact-force PI at the landing foot (eq. 11–14); ``controller.p3``."""

    omega_n: float = 6.0
    """Pole placement of f_j(s) = s² + k_pf s + k_if: natural frequency ω, rad/s
    (k_if = ω², s⁻²). Measured on ``flat_halfstep``: 4–6 cut the landing peak by 30 %; 10
    and more lift the foot off the pad and it lands again harder (README, P3)."""
    zeta: float = 1.0
    """Damping ratio ζ (k_pf = 2ζω, s⁻¹)."""
    axes: list[str] = field(default_factory=lambda: ["fz"])
    """Components of ΔF fed back, among fx fy fz mx my mz (the others get no feedback);
    adding mx, my raised the peak (measured)."""
    window: float = 0.05
    """K ≠ 0 for this long after a measured touch-down, s (the impact; 0.08 s already let the
    correction lift the foot, measured)."""
    f_max: float = 400.0
    """Cap on the force part of the correction F_c, N."""
    m_max: float = 60.0
    """Cap on the moment part of F_c, N·m."""
    fade: float = 1.0
    """K ramps from 1 to 0 over this fraction of the window (a step back to 0 throws the
    foot: P1 then pulls it back onto the nominal path at once)."""

    def gains(self) -> ImpactGains:
        """The PI's numbers (raises ValueError naming the key for a value out of range)."""
        return impact_gains(self.omega_n, self.zeta, self.axes, self.window, self.f_max,
                            self.m_max, self.fade)

    def validate(self) -> None:
        self.gains()


@dataclass(frozen=True)
class ImpactGains:
    """Numbers of the PI of eq. 11–13 (from :class:`ImpactConfig`)."""

    kpf: np.ndarray  # (6,) s⁻¹
    kif: np.ndarray  # (6,) s⁻²
    window: float  # s
    f_max: float  # N
    m_max: float  # N·m
    fade: float = 1.0  # fraction of the window over which K ramps from 1 to 0


def impact_gains(omega_n: float, zeta: float, axes: list[str] | tuple[str, ...], window: float,
                 f_max: float, m_max: float, fade: float = 1.0) -> ImpactGains:
    """Pole placement f_j(s) = s² + k_pf s + k_if = s² + 2ζω s + ω² on the chosen ``axes``
    (names from :data:`AXES`); the other axes get zero gains (no feedback)."""
    if not omega_n > 0:
        raise ValueError(f"ImpactConfig.omega_n must be > 0 rad/s, got {omega_n}")
    if not zeta > 0:
        raise ValueError(f"ImpactConfig.zeta must be > 0, got {zeta}")
    bad = [a for a in axes if a not in AXES]
    if bad:
        raise ValueError(f"ImpactConfig.axes must be among {AXES}, got {bad}")
    on = np.array([a in axes for a in AXES], dtype=float)
    if not 0.0 < fade <= 1.0:
        raise ValueError(f"ImpactConfig.fade must be in (0, 1], got {fade}")
    if not window > 0:
        raise ValueError(f"ImpactConfig.window must be > 0 s, got {window}")
    if not (f_max >= 0 and m_max >= 0):
        raise ValueError(f"ImpactConfig.f_max and m_max must be >= 0, got {f_max}, {m_max}")
    return ImpactGains(kpf=2 * zeta * omega_n * on, kif=omega_n ** 2 * on, window=window,
                       f_max=f_max, m_max=m_max, fade=fade)


def _cross(a: tuple, b: tuple) -> tuple[float, float, float]:
    """``np.cross`` of two 3-vectors in Python floats, its products and differences in its
    order (the same bits; numpy's call is ≈ 17 µs, the impact step takes five)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _wrench(r: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(6,) [Σ f_c; Σ r_c × f_c] of forces f (n, 3) at points r (n, 3): numpy's
    ``np.concatenate([f.sum(axis=0), np.cross(r, f).sum(axis=0)])``, the same operations in
    the same order in Python floats (the sums start at +0.0, as numpy's)."""
    out = [0.0] * 6
    for rc, fc in zip(r.tolist(), f.tolist(), strict=True):
        m = _cross(rc, fc)
        for a in range(3):
            out[a] += fc[a]
            out[3 + a] += m[a]
    return np.array(out)


def _norm(x: np.ndarray) -> float:
    """``np.linalg.norm`` of a float vector as numpy computes it (√(x·x)), without its call."""
    x = x.ravel(order="K")
    return math.sqrt(x.dot(x))


def clamp_wrench(F: np.ndarray, f_max: float, m_max: float) -> np.ndarray:
    """(6,) the wrench [f; m] with |f| ≤ f_max (N) and |m| ≤ m_max (N·m), each scaled down
    along its own direction."""
    f, mo = F[:3], F[3:]
    nf, nm = _norm(f), _norm(mo)
    if nf > f_max:
        f = f * (f_max / nf)
    if nm > m_max:
        mo = mo * (m_max / nm)
    return np.concatenate([f, mo])


class ImpactController:
    """P3 ``torques(state, ref) -> (18,)`` N·m; call after P1 has updated ``model`` this step."""

    def __init__(self, model: RobotModel, gains: ImpactGains, dt: float, sole_offset: np.ndarray):
        self.model = model
        self.g = gains
        self.dt = dt
        self.sole_offset = np.asarray(sole_offset, float)  # (3,) sole origin in the foot frame
        self.reset_episode()

    def reset_episode(self) -> None:
        self.contact = (True, True)  # measured contact at the last step [left, right]
        self.foot = -1  # landing foot while K = 1, else −1
        self.t_on = 0.0
        self.I_dF = np.zeros(6)  # ∫ΔF dt
        self.I_Q = np.zeros(6)  # ∫Q dt  (F_c = −∫Q dt)
        self.dF = np.zeros(6)
        self.F_c = np.zeros(6)
        self._cleared = True  # ΔF and F_c are zero (an idle step need not clear them again)

    @property
    def K(self) -> float:
        """The switch K of Fig. 4: 1 while the impact controller acts (before the fade)."""
        return 1.0 if self.foot >= 0 else 0.0

    def sole_wrench(self, state: State, foot: int) -> np.ndarray:
        """(6,) measured ground wrench [F; M] on ``foot`` about its sole origin, world axes."""
        m = self.model
        s = m.foot_pos[foot] + m.foot_rot[foot] @ self.sole_offset
        f = state.corner_forces[foot]  # (4, 3)
        r = state.corner_points[foot] - s
        return _wrench(r, f)  # [Σ f; Σ r × f]

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        """P̂3 (18,) N·m of this step (:meth:`update`, then eq. 14)."""
        if not self.update(state, ref):
            return np.zeros(18)
        i = self.foot
        f, mo = self.F_c[:3], self.F_c[3:]
        m = self.model
        o_to_s = m.foot_rot[i] @ self.sole_offset  # sole origin − foot origin, world
        at_foot = np.concatenate([f, mo + _cross(o_to_s.tolist(), f.tolist())])  # about o
        return -(m.J_foot(i)[:, 6:].T @ at_foot)  # eq. 14: P̂3 = −Ĵ_jᵀ F_c

    def update(self, state: State, ref: Reference) -> bool:
        """This step's switch K and corrective wrench :attr:`F_c` on :attr:`foot` (eq. 11–13),
        without the joint torques (q_ref takes the wrench itself:
        :meth:`~bipedrl.control.qref.FootholdQRef.absorb_p3`); whether P3 acts (K = 1)."""
        sup = state.support
        contact = (sup in ("left", "double"), sup in ("right", "double"))
        for i in (0, 1):
            # touch-down of foot i: K = 1 (a rebound inside the window does not restart it)
            if contact[i] and not self.contact[i] and self.foot != i:
                self.foot, self.t_on = i, state.t
                self.I_dF[:] = 0.0
                self.I_Q[:] = 0.0
        self.contact = contact
        i = self.foot
        if i < 0 or state.t - self.t_on >= self.g.window or not any(contact):
            self.foot = -1
            if not self._cleared:  # (two numpy fills of ≈ 0.3 µs each, idle step after step)
                self.dF[:] = 0.0
                self.F_c[:] = 0.0
                self._cleared = True
            return False
        self._cleared = False
        g, dt = self.g, self.dt
        self.dF = self.sole_wrench(state, i) - ref.F0_landing  # ΔF = F − F0 (eq. 11)
        self.I_dF += self.dF * dt
        Q = g.kpf * self.dF + g.kif * self.I_dF  # eq. 13
        self.I_Q += Q * dt
        F_c = -self.I_Q  # eq. 11 without F0 (module docstring)
        age = (state.t - self.t_on) / g.window  # in [0, 1)
        if age > 1.0 - g.fade:  # K ramps back to 0 over the last ``fade`` of the window
            F_c = F_c * ((1.0 - age) / g.fade)
        self.F_c = clamp_wrench(F_c, g.f_max, g.m_max)
        return True


__all__ = ["AXES", "ImpactController", "ImpactGains", "impact_gains"]
