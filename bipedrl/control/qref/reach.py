"""The pelvis height re-planned from the ground the feet measure (``reach_ratio``).

The nominal gait is planned on flat ground with its legs near full reach: the trailing leg at
its lift-off is at 0.976 of L1 + L2 (hip pitch axis to ankle pitch axis). q_ref keeps the
pelvis at the nominal height above the ground *under the pelvis*; on a plane rising by γ1
along the walk the trailing foot lies dx · tan γ1 lower than that ground (≈ 35 mm at 5°), and
a lateral slope lowers one foot by its half spacing · tan γ2. The leg then runs out of reach
(1.010 of L1 + L2 at 5°) 15 ms into its swing: its knee snaps straight, the foot strikes the
ground and the robot is thrown (every γ1 = +5° walk of ``robust_slopes``).

Here the pelvis is lowered by one constant δ for the ground plane the latched feet measure:
the least δ that keeps every leg of the plan, placed on that plane as q_ref places it, within
``reach_ratio`` of full reach (:func:`pelvis_drop`). δ changes only when the measured plane
does (at the start, from both feet; then at each touch-down, from the landing foot), and it
moves to its new value along a smoothstep over ``reach_ramp`` (C¹: no velocity jump, the
acceleration 6 δ / T² — 0.2 m/s² for 30 mm over 1 s — far below what the pads' ≈ 80 rad/s
vertical mode answers to). Lowering the pelvis continuously whenever a leg came near full reach
(``reach_margin``, docs/removed.md) acted all through the walk and excited that mode.

On flat ground the plan's legs stay within ``reach_ratio`` (≥ 0.977), and δ = 0.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class LegGeometry(NamedTuple):
    """The plan's legs, once per gait (N samples, flat ground)."""

    base: np.ndarray  # (N, 3) pelvis, m
    feet: np.ndarray  # (N, 2, 3) sole origins [left, right], m
    support: np.ndarray  # (N,) the foot the other is placed from (the loaded one), 0 / 1
    hips: np.ndarray  # (2, 3) hip pitch axes in the pelvis frame, m
    legs: tuple[float, float, float]  # L1, L2, L3, m
    ankle_h: float  # ankle-roll axis above the sole, m


def leg_geometry(gait, hips: np.ndarray, legs: tuple[float, float, float],
                 ankle_h: float) -> LegGeometry:
    """The :class:`LegGeometry` of a nominal gait (its pelvis, soles, swing labels)."""
    sup = np.asarray(gait.support).astype(str)
    lw = np.asarray(gait.left_weight, float)
    # the support foot: the one not swinging; in double support the more loaded one
    support = np.where(sup == "left", 0, np.where(sup == "right", 1, np.where(lw >= 0.5, 0, 1)))
    return LegGeometry(np.asarray(gait.base_pos, float), np.asarray(gait.foot_pos, float),
                       support.astype(np.int64), np.asarray(hips, float), legs, ankle_h)


def ground_rotation(n: np.ndarray) -> np.ndarray:
    """(3, 3) the rotation without yaw that turns the world z axis onto the unit normal n."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    v = np.array([-n[1], n[0], 0.0])  # e_z × n
    s, c = np.linalg.norm(v), n[2]
    if s < 1e-15:
        return np.eye(3)
    k = v / s
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * K + (1.0 - c) * (K @ K)


def leg_targets(geo: LegGeometry, n: np.ndarray) -> np.ndarray:
    """(N, 2, 3) each leg's IK target (the ankle pitch axis as :func:`~.targets.leg_kernel`
    aims it) relative to its hip, pelvis upright, on the plane through the world origin with
    unit normal ``n``: the support sole on the plane under its planned place, the other foot
    placed from it in the plane's frame (as q_ref's swing target), the pelvis at its nominal
    height above the ground under it (as q_ref's foothold target), m."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    Rg = ground_rotation(n)
    L3 = geo.legs[2]

    def height(x, y):  # the plane's z over (x, y)
        return -(n[0] * x + n[1] * y) / n[2]

    N = geo.base.shape[0]
    idx = np.arange(N)
    fs = geo.feet[idx, geo.support]  # (N, 3) support soles of the plan
    p_s = fs.copy()
    p_s[:, 2] = height(fs[:, 0], fs[:, 1]) + fs[:, 2]
    pelvis = geo.base.copy()
    pelvis[:, 2] += height(pelvis[:, 0], pelvis[:, 1])
    # the foot's tilt under an upright pelvis moves the ankle pitch axis (leg_kernel)
    pitch = -np.arcsin(np.clip(Rg[2, 0], -1.0, 1.0))
    sx, sz = -L3 * np.sin(pitch), -L3 * np.cos(pitch) + L3
    out = np.empty((N, 2, 3))
    for i in (0, 1):
        sole = p_s + (geo.feet[:, i] - fs) @ Rg.T
        foot = sole + geo.ankle_h * n - (pelvis + geo.hips[i])
        t = foot.copy()
        for _ in range(2):  # leg_kernel's fixed point on the hip roll
            hr = np.arctan2(t[:, 1], -t[:, 2])
            t[:, 0] = foot[:, 0] - sx
            t[:, 1] = foot[:, 1] + np.sin(hr) * sz
            t[:, 2] = foot[:, 2] - np.cos(hr) * sz
        out[:, i] = t
    return out


def reach_ratios(geo: LegGeometry, n: np.ndarray) -> np.ndarray:
    """(N, 2) each leg's distance hip pitch – ankle pitch axis over L1 + L2 on the plane of
    normal ``n`` (:func:`leg_targets`; > 1: out of reach)."""
    L1, L2, L3 = geo.legs
    d = leg_targets(geo, n)
    az = -np.hypot(d[..., 1], d[..., 2]) + L3
    return np.sqrt(d[..., 0] ** 2 + az ** 2) / (L1 + L2)


def pelvis_drop(geo: LegGeometry, n: np.ndarray, ratio: float) -> float:
    """δ ≥ 0, m: the least lowering of the pelvis (all along the walk) that keeps every leg
    on the plane of normal ``n`` within ``ratio`` of L1 + L2 (:func:`reach_ratios`); 0 where
    the plan's legs are already within it (flat ground). A leg whose horizontal reach alone
    exceeds ``ratio`` is left to the lowering that brings it nearest."""
    L1, L2, L3 = geo.legs
    d = leg_targets(geo, n)
    r = ratio * (L1 + L2)
    A = L3 + np.sqrt(np.maximum(r * r - d[..., 0] ** 2, 0.0))  # the largest |w| allowed
    B = np.sqrt(np.maximum(A * A - d[..., 1] ** 2, 0.0))  # the largest |dz| allowed
    return float(max(0.0, np.max(-d[..., 2] - B)))


def smoothstep(s: float) -> float:
    """3 s² − 2 s³ on [0, 1] (0 below, 1 above): C¹ at both ends."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * (3.0 - 2.0 * s)


__all__ = ["LegGeometry", "ground_rotation", "leg_geometry", "leg_targets", "pelvis_drop",
           "reach_ratios", "smoothstep"]
