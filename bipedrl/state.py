"""What the controller sees: :class:`State` (sensors) and :class:`Reference` (nominal).

The controller never calls PyBullet; it gets a :class:`State` each control step
and keeps its own model. All arrays of joint values are in the fixed URDF order
of :data:`bipedrl.robot.joints.URDF_JOINTS`; the paper's numbering is a view.
Frames: world = ground-fixed, z up against gravity (on a slope the ground plane is
inclined in this frame). Units SI.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Support = Literal["left", "right", "double", "none"]
FEET = ("left", "right")


@dataclass
class BodyState:
    """Where the robot is and how it moves: joints and the floating base (SI, world frame).
    Every run starts from one (:data:`InitialState`); a :class:`State` adds the sensors."""

    q: np.ndarray
    """(18,) joint angles, rad (URDF order)."""
    dq: np.ndarray
    """(18,) joint velocities, rad/s."""
    base_pos: np.ndarray
    """(3,) position of the pelvis frame (its centre of mass) in the world, m."""
    base_quat: np.ndarray
    """(4,) orientation of the pelvis in the world, quaternion x, y, z, w."""
    base_lin_vel: np.ndarray
    """(3,) linear velocity of the pelvis frame origin, world frame, m/s."""
    base_ang_vel: np.ndarray
    """(3,) angular velocity of the pelvis, world frame, rad/s."""


InitialState = BodyState
"""Where the plant starts (world frame), before it is placed on the (inclined) ground."""


@dataclass(kw_only=True)
class State(BodyState):
    """Sensor readings at one control step (SI units, world frame unless said): the body state
    the joint encoders and the pelvis IMU give, and the sole sensors."""

    t: float
    """Simulated time, s."""
    sole_forces: np.ndarray
    """(2, 4) the sensors F1..F4 of each sole [left, right]: force along the sole normal, N."""
    corner_points: np.ndarray
    """(2, 4, 3) world positions of the four sole corners of each foot, m."""
    corner_forces: np.ndarray
    """(2, 4, 3) full ground-reaction force at each corner, world frame, N."""
    support: Support = "double"
    """Which foot supports the robot (from the sole sensors, with hysteresis)."""

    def foot_normal_force(self) -> np.ndarray:
        """(2,) total sole-normal force of each foot [left, right], N: numpy's
        ``sole_forces.sum(axis=1)`` to the bit (its order, from +0.0), in Python floats (the
        loop asks it every step; numpy's reduction is ≈ 2 µs of call)."""
        (a0, a1, a2, a3), (b0, b1, b2, b3) = self.sole_forces.tolist()
        return np.array((0.0 + a0 + a1 + a2 + a3, 0.0 + b0 + b1 + b2 + b3))

    def foot_wrench(self, origin: np.ndarray | None = None) -> np.ndarray:
        """(2, 6) ground-reaction wrench [F; M] on each foot, world axes, N and N·m, the moment
        taken about ``origin`` (2, 3) (default: the centroid of each sole's corners)."""
        o = self.corner_points.mean(axis=1) if origin is None else np.asarray(origin, float)
        r = self.corner_points - o[:, None, :]  # (2, 4, 3)
        f = self.corner_forces
        return np.concatenate([f.sum(axis=1), np.cross(r, f).sum(axis=1)], axis=1)


@dataclass
class Reference:
    """The nominal motion at one control step (URDF order), from the gait."""

    q0: np.ndarray
    """(18,) nominal joint angles, rad."""
    dq0: np.ndarray
    """(18,) nominal joint velocities, rad/s."""
    ddq0: np.ndarray
    """(18,) nominal joint accelerations, rad/s²."""
    zmp0: np.ndarray = field(default_factory=lambda: np.zeros(2))
    """(2,) nominal ZMP 0_zmp in the world x, y, m."""
    sole_forces0: np.ndarray = field(default_factory=lambda: np.zeros((2, 4)))
    """(2, 4) nominal sensor forces F_i^0 of each sole, N."""
    support: Support = "double"
    """Nominal support phase."""
    F0_landing: np.ndarray = field(default_factory=lambda: np.zeros(6))
    """(6,) nominal ground wrench [F; M] of the landing foot about its sole origin, world axes,
    N and N·m (0 outside the weight acceptance; F0 of eq. 11–12)."""
