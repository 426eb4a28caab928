"""Gains of eq. 3 by pole placement, and per-joint-group vectors (Kp, Kv, torque limits).

With Ĥ = H and ĥ = h the law of eq. 3 decouples the joints into n subsystems with
characteristic polynomial f_i(s) = s² + k_v^i s + k_p^i (Sect. 4.1). Placing both
poles at natural frequency ω_n and damping ratio ζ gives

    k_p = ω_n²,   k_v = 2 ζ ω_n.

Joint groups: ``legs`` (ankle, knee, hip joints of both legs), ``waist`` (waist
pitch, roll), ``arms`` (shoulders, elbows).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bipedrl.robot.joints import URDF_JOINTS, joint_kind

GROUPS = ("legs", "waist", "arms")
_GROUP_OF_KIND = {
    "ankle_roll": "legs", "ankle_pitch": "legs", "knee": "legs", "hip_pitch": "legs",
    "hip_yaw": "legs", "hip_roll": "legs", "waist_pitch": "waist", "waist_roll": "waist",
    "shoulder": "arms", "elbow": "arms",
}
JOINT_GROUP: tuple[str, ...] = tuple(_GROUP_OF_KIND[joint_kind(n)] for n in URDF_JOINTS)
"""Group of each joint, URDF order (18,)."""


def gains(omega_n: float, zeta: float) -> tuple[float, float]:
    """(k_p s⁻², k_v s⁻¹) placing the roots of s² + k_v s + k_p at ω_n (rad/s), damping ζ."""
    if omega_n <= 0.0 or zeta <= 0.0:
        raise ValueError(f"pole placement needs omega_n > 0 and zeta > 0, got {omega_n}, {zeta}")
    return omega_n**2, 2.0 * zeta * omega_n


@dataclass
class PolePlacement:
    """Closed-loop poles of one joint group."""

    omega_n: float = 20.0
    """Natural frequency, rad/s (k_p = ω_n²; 20 rad/s -> k_p = 400 s⁻²)."""
    zeta: float = 1.0
    """Damping ratio (1 = critically damped: k_v = 2 √k_p)."""


@dataclass
class GainConfig:
    """Poles per joint group for eq. 3."""

    legs: PolePlacement = field(default_factory=PolePlacement)
    """Ankles, knees, hips."""
    waist: PolePlacement = field(default_factory=PolePlacement)
    """Waist pitch and roll."""
    arms: PolePlacement = field(default_factory=PolePlacement)
    """Shoulders and elbows."""
    swing_omega_n: float = 0.0
    """Natural frequency of a leg whose sole carries less than ``swing_force`` (the swing leg),
    rad/s, with the legs' ζ; 0 = the legs' poles. The swing leg carries no load and its own
    tracking error sets the landing: on the 3° downhill its sole ran 0.4 → 1.4 mm below q_ref's
    target over the last 70 ms and touched down ≈ 25 ms early. 25 rad/s (stance legs at 20)
    measured: hybrid 10-step walks on 61 of 75 slope cells × seeds (|γ1| ≤ 3°, |γ2| ≤ 2°, seeds
    0–4) against 52, the 3° downhill 8 of 15 against 0; at 35 rad/s 21 of 45 (seeds 0–2)."""
    swing_force: float = 20.0
    """Sole force below which a leg takes ``swing_omega_n``, N."""


def per_group(values: dict[str, float]) -> np.ndarray:
    """(18,) vector, URDF order, from one value per group {'legs', 'waist', 'arms'}."""
    missing = set(GROUPS) - set(values)
    if missing:
        raise KeyError(f"missing joint groups {sorted(missing)}; valid groups: {GROUPS}")
    return np.array([float(values[g]) for g in JOINT_GROUP])


def swing_gains(cfg: GainConfig) -> tuple[float, float] | None:
    """(k_p, k_v) of an unloaded leg (``swing_omega_n``), or None when it keeps the legs'."""
    if cfg.swing_omega_n <= 0.0:
        return None
    return gains(cfg.swing_omega_n, cfg.legs.zeta)


def joint_gains(cfg: GainConfig | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Diagonals of Kp (18,) s⁻² and Kv (18,) s⁻¹, URDF order, from the group poles."""
    cfg = cfg or GainConfig()
    kp_kv = {g: gains(getattr(cfg, g).omega_n, getattr(cfg, g).zeta) for g in GROUPS}
    return (per_group({g: kp_kv[g][0] for g in GROUPS}),
            per_group({g: kp_kv[g][1] for g in GROUPS}))
