"""Displace P_dr from the passive joints 1′, 2′ to powered joints: eq. 9 and eq. 10.

P_dr = (P_dr,x, P_dr,y) is the torque to produce about the ZMP axes x, y (joints 1′, 2′ of
Fig. 1). Two modes:

* ``"ankle"`` (eq. 9): P̂2(1) = P_dr,x at the ankle roll, P̂2(2) = P_dr,y at the ankle pitch;
* ``"ankle_hip_waist"`` (eq. 10): P_dr,x/3 each to joints 1 (ankle roll), 6 (hip roll),
  14 (waist roll); P_dr,y/3 each to joints 2 (ankle pitch), 4 (hip pitch), 13 (waist pitch).

Support: in single support the joints of the supporting leg (paper numbering follows the
support leg); in double support ("double") each leg joint of *both* legs gets half of its
share (so the two feet together still receive the full moment), the waist its full share;
with no foot on the ground ("none") nothing is applied.

Sign convention (quasi-static reaction argument; the integrator checks it on the robot).
P_dr is meant as the *change of the ground-reaction moment* acting on the robot about the
x/y axes through 0_zmp that the compensator asks for: P_dr,x > 0 must raise M_x^(zmp), the
same quantity whose deviation is ΔM. The returned torques are in the plant's URDF convention:
a joint torque τ acts with +τ on the joint's child link (the side away from the pelvis) about
the joint axis and with −τ on its parent. All joint axes of both legs and the waist are +x or
+y of their frames (no mirrored axes, see :mod:`bipedrl.robot.urdf`).

* leg joints (ankle, hip): the child side is the chain down to the support foot. If that
  chain is held by its other joints and moves little, the ground must balance the +τ it
  receives, so the ground-reaction moment changes by −τ. Hence τ = −share·P_dr.
  (In the paper's foot-as-base view the ankle torque acts +τ on the leg above, −τ on the
  foot: the same physical torque with the opposite sign.)
* waist joints: the child is the upper trunk; the pelvis with the legs (the side touching
  the ground) receives −τ, so the ground moment changes by +τ. Hence τ = +share·P_dr.

Axes are taken as aligned with the ZMP frame (feet flat, trunk upright), as in the paper.
"""

from __future__ import annotations

from functools import cache
from typing import Literal

import numpy as np

from bipedrl.robot.joints import N_JOINTS, URDF_INDEX

Mode = Literal["ankle", "ankle_hip_waist"]
MODES = ("ankle", "ankle_hip_waist")
SUPPORTS = ("left", "right", "double", "none")

# (joint kind, ZMP axis index 0=x / 1=y, share of P_dr, sign, is a leg joint), per mode
_JOINTS: dict[str, tuple[tuple[str, int, float, float, bool], ...]] = {
    "ankle": (  # eq. 9: paper joints 1, 2
        ("ankle_roll", 0, 1.0, -1.0, True),
        ("ankle_pitch", 1, 1.0, -1.0, True),
    ),
    "ankle_hip_waist": (  # eq. 10: paper joints 1, 6, 14 (x) and 2, 4, 13 (y)
        ("ankle_roll", 0, 1.0 / 3.0, -1.0, True),
        ("hip_roll", 0, 1.0 / 3.0, -1.0, True),
        ("waist_roll", 0, 1.0 / 3.0, +1.0, False),
        ("ankle_pitch", 1, 1.0 / 3.0, -1.0, True),
        ("hip_pitch", 1, 1.0 / 3.0, -1.0, True),
        ("waist_pitch", 1, 1.0 / 3.0, +1.0, False),
    ),
}


@cache
def distribution_matrix(mode: Mode, support: str) -> np.ndarray:
    """D (18, 2) with τ_urdf = D @ P_dr (eq. 9 or 10, URDF order and sign convention); read-only."""
    if mode not in MODES:
        raise ValueError(f"distribution mode must be one of {MODES}, got {mode!r}")
    if support not in SUPPORTS:
        raise ValueError(f"support must be one of {SUPPORTS}, got {support!r}")
    D = np.zeros((N_JOINTS, 2))
    if support == "none":
        return D
    legs = ("left", "right") if support == "double" else (support,)
    for kind, axis, share, sign, is_leg in _JOINTS[mode]:
        if is_leg:
            for side in legs:
                D[URDF_INDEX[f"{side}_{kind}"], axis] += sign * share / len(legs)
        else:
            D[URDF_INDEX[kind], axis] += sign * share
    D.flags.writeable = False
    return D


def distribute(P_dr: np.ndarray, mode: Mode, support: str) -> np.ndarray:
    """Compensation torques P̂2 (18,) in URDF order (N·m) for P_dr (2,) N·m (eq. 9 / eq. 10)."""
    return distribution_matrix(mode, support) @ np.asarray(P_dr, dtype=float)


