"""Joint names, the fixed URDF order, and the paper's numbering 1–18 (Fig. 1).

The URDF has a fixed joint order (:data:`URDF_JOINTS`); every array of 18 joint
values in bipedrl (``q``, ``dq``, torques) is in that order. The paper numbers
joints relative to the *supporting* leg: 1–6 are the support leg from the ankle
up, 7–12 the same joints of the swing leg, 13–14 the waist, 15–18 the arms. When
the support changes, the numbering swaps legs; :func:`paper_to_urdf` gives the
permutation for either support.

    paper  joint              axis     paper  joint              axis
    1      ankle roll         x        7–12   same, swing leg
    2      ankle pitch        y        13     waist pitch        y
    3      knee               y        14     waist roll         x
    4      hip pitch          y        15     shoulder (support side)  y
    5      hip yaw            z        16     elbow (support side)     y
    6      hip roll           x        17–18  shoulder, elbow (swing side)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Side = Literal["left", "right"]

LEG_JOINTS = ("ankle_roll", "ankle_pitch", "knee", "hip_pitch", "hip_yaw", "hip_roll")
"""Leg joints in the paper's order 1..6 (from the foot up)."""

AXES = {
    "ankle_roll": "x",
    "ankle_pitch": "y",
    "knee": "y",
    "hip_pitch": "y",
    "hip_yaw": "z",
    "hip_roll": "x",
    "waist_pitch": "y",
    "waist_roll": "x",
    "shoulder": "y",
    "elbow": "y",
}


@dataclass(frozen=True)
class JointLimits:
    lower: float  # rad
    upper: float  # rad


LIMITS: dict[str, JointLimits] = {
    "ankle_roll": JointLimits(-0.6, 0.6),
    "ankle_pitch": JointLimits(-1.0, 1.0),
    "knee": JointLimits(-0.05, 2.5),
    "hip_pitch": JointLimits(-2.0, 1.0),
    "hip_yaw": JointLimits(-0.8, 0.8),
    "hip_roll": JointLimits(-0.6, 0.6),
    "waist_pitch": JointLimits(-0.8, 0.8),
    "waist_roll": JointLimits(-0.5, 0.5),
    "shoulder": JointLimits(-3.0, 3.0),
    "elbow": JointLimits(-2.6, 0.05),
}


def _leg_urdf_order(side: str) -> list[str]:
    # URDF order is parent first: from the pelvis down.
    return [f"{side}_{j}" for j in reversed(LEG_JOINTS)]


URDF_JOINTS: tuple[str, ...] = tuple(
    _leg_urdf_order("left")
    + _leg_urdf_order("right")
    + ["waist_pitch", "waist_roll", "left_shoulder", "left_elbow", "right_shoulder", "right_elbow"]
)
"""The 18 revolute joints in URDF (and array) order."""

N_JOINTS = 18
assert len(URDF_JOINTS) == N_JOINTS

URDF_INDEX = {name: i for i, name in enumerate(URDF_JOINTS)}

LEG_SLICES = (slice(0, 6), slice(6, 12))
"""The URDF-order joints of the left and of the right leg (pelvis down to the ankle roll)."""
assert all(URDF_JOINTS[s][0].endswith("hip_roll") for s in LEG_SLICES)


def joint_kind(name: str) -> str:
    """'left_knee' -> 'knee', 'waist_roll' -> 'waist_roll'."""
    for prefix in ("left_", "right_"):
        if name.startswith(prefix):
            return name[len(prefix):]
    return name


def other(side: Side) -> Side:
    return "right" if side == "left" else "left"


def paper_names(support: Side) -> list[str]:
    """Joint names for paper numbers 1..18 given the supporting leg."""
    swing = other(support)
    return (
        [f"{support}_{j}" for j in LEG_JOINTS]
        + [f"{swing}_{j}" for j in LEG_JOINTS]
        + ["waist_pitch", "waist_roll"]
        + [f"{support}_shoulder", f"{support}_elbow", f"{swing}_shoulder", f"{swing}_elbow"]
    )


def paper_to_urdf(support: Side) -> np.ndarray:
    """perm (18,) with ``x_urdf[perm[i]] = x_paper[i]``: paper number i+1 -> URDF index."""
    return np.array([URDF_INDEX[n] for n in paper_names(support)], dtype=int)


def to_paper(x_urdf: np.ndarray, support: Side) -> np.ndarray:
    """Reorder an (…, 18) URDF-ordered array into paper numbering 1..18."""
    return np.asarray(x_urdf)[..., paper_to_urdf(support)]


def from_paper(x_paper: np.ndarray, support: Side) -> np.ndarray:
    """Inverse of :func:`to_paper`."""
    out = np.empty_like(np.asarray(x_paper, dtype=float))
    out[..., paper_to_urdf(support)] = x_paper
    return out


def paper_sides(support: np.ndarray) -> np.ndarray:
    """(N,) the leg the paper numbering follows: the single-support leg, held through
    double support; before the first single support, the first one that comes."""
    sides = np.array([s if s in ("left", "right") else "" for s in support.astype(str)],
                     dtype=object)
    single = [s for s in sides if s]
    last = single[0] if single else "left"
    for k, s in enumerate(sides):
        if s:
            last = s
        sides[k] = last
    return sides.astype(str)
