"""Analytic inverse kinematics of a leg for an upright pelvis and a flat foot.

Leg chain (URDF, from the pelvis down): hip roll (x) – hip yaw (z) – hip pitch (y) –
knee (y) – ankle pitch (y) – ankle link (length L3 along −z) – ankle roll (x) – foot.
With the pelvis upright, the foot flat and no turning (hip yaw = 0), the foot
orientation R_x(θ_hr) R_y(θ_hp + θ_kn + θ_ap) R_x(θ_ar) = I requires

    θ_hp + θ_kn + θ_ap = 0,   θ_ar = −θ_hr,

so in the hip-roll frame the leg is a planar two-link chain (thigh L1, shin L2)
plus the ankle link L3 kept parallel to the hip-roll z axis. With d = p_foot − p_hip
(world = pelvis frame, upright):

    d = R_x(θ_hr) [u, 0, w]ᵀ,  w = −√(d_y² + d_z²),  θ_hr = atan2(d_y, −d_z),
    (u, w + L3) = −L1 (sin θ_hp, cos θ_hp) − L2 (sin(θ_hp+θ_kn), cos(θ_hp+θ_kn)),

solved with the knee bent forward (θ_kn > 0, the knee limits allow −0.05..2.5 rad).
"""

from __future__ import annotations

import numpy as np

from bipedrl.robot.params import RobotParams


class UnreachableError(ValueError):
    """The foot target is farther from the hip than the stretched leg."""


def hip_offsets(params: RobotParams) -> np.ndarray:
    """(2, 3) hip joint positions of [left, right] in the pelvis frame, m."""
    g, lt = params.geometry, params.links["lower_trunk"].length
    return np.array([[0.0, g.hip_width / 2, -lt / 2], [0.0, -g.hip_width / 2, -lt / 2]])


def leg_ik(params: RobotParams, hip_pos: np.ndarray, foot_pos: np.ndarray) -> np.ndarray:
    """Leg joint angles for hip positions and foot-frame positions (M, 3) each.

    Returns (M, 6) rad in URDF order [hip_roll, hip_yaw, hip_pitch, knee, ankle_pitch,
    ankle_roll]. ``foot_pos`` is the foot frame (on the ankle-roll axis), not the sole.
    """
    L1 = params.links["thigh"].length
    L2 = params.links["shin"].length
    L3 = params.links["ankle"].length
    d = np.asarray(foot_pos, float) - np.asarray(hip_pos, float)  # (M, 3)
    w = -np.hypot(d[:, 1], d[:, 2])
    hr = np.arctan2(d[:, 1], -d[:, 2])
    u, az = d[:, 0], w + L3
    r2 = u * u + az * az
    c_kn = (r2 - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    if np.any(c_kn > 1.0 + 1e-12):
        k = int(np.argmax(c_kn))
        raise UnreachableError(
            f"leg IK: hip-to-ankle distance {np.sqrt(r2[k]):.4f} m exceeds the leg "
            f"length {L1 + L2:.4f} m (sample {k}); lower gait.com_height")
    kn = np.arccos(np.clip(c_kn, -1.0, 1.0))
    alpha = np.arctan2(-u, -az)
    beta = np.arctan2(L2 * np.sin(kn), L1 + L2 * np.cos(kn))
    hp = alpha - beta
    ap = -(hp + kn)
    zero = np.zeros_like(hr)
    return np.stack([hr, zero, hp, kn, ap, -hr], axis=1)
