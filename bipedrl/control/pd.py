"""The stand-in tracking term: joint PD + gravity compensation.

    P1 = Kp (q0 − q) + Kd (q̇0 − q̇) + τ_g(q)

τ_g holds the robot's weight with both feet on the ground: from the model's
static equation h(q, 0) = Sᵀτ + J_cᵀ f, the six base rows fix the contact forces
(minimum-norm f over the eight sole corners), the joint rows then give
τ_g = h_j − J_{c,j}ᵀ f. It uses the controller's model only (never the plant).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from bipedrl.model.dynamics import N_BASE, RobotModel
from bipedrl.robot.joints import URDF_JOINTS, joint_kind
from bipedrl.state import Reference, State


@dataclass
class PDConfig:
    """Gains of the stand-in joint PD (``controller.tracking=pd``); the controller config
    inherits these keys (``controller.kp_leg`` …)."""

    kp_leg: float = 3000.0
    """PD: stiffness of the leg joints, N·m/rad."""
    kd_leg: float = 20.0
    """PD: damping of the leg joints, N·m·s/rad. On the footpad 60 made the standing robot
    chatter at 1 ms (measured; the hip-yaw axis sees only the leg's small inertia about its
    own length, ≈ 0.04 kg·m², so explicit damping is bounded by about 2·I/dt)."""
    kd_ankle: float = 5.0
    """PD: damping of the ankle roll and pitch joints, N·m·s/rad. At dt = 1 ms the light foot
    bounds it: above about 2·I/dt ≈ 12 N·m·s/rad (I ≈ 0.006–0.009 kg·m² about the ankle axes)
    explicit joint damping destabilises a foot that is not held by a rigid contact."""
    kp_upper: float = 1500.0
    """PD: stiffness of waist and arm joints, N·m/rad."""
    kd_upper: float = 30.0
    """PD: damping of waist and arm joints, N·m·s/rad."""
    gravity_compensation: bool = True
    """PD: add the model's static joint torques (feet on the ground) to the PD."""

    def validate(self) -> None:
        if not self.kd_ankle <= 12.0:
            raise ValueError(f"{type(self).__name__}.kd_ankle must be <= 12 N·m·s/rad at "
                             "dt = 1 ms (2·I/dt of the foot); larger destabilises the foot")


def posture_pd(q: np.ndarray, dq: np.ndarray, kp: float, kd: float) -> np.ndarray:
    """Joint PD holding the posture q0 = 0 (the toy's "tracking"): τ = −K_p q − K_d q̇, N·m."""
    return -kp * np.asarray(q, float) - kd * np.asarray(dq, float)


def pd_gains(cfg: PDConfig) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal Kp (N·m/rad) and Kd (N·m·s/rad), (18,) each, URDF order."""
    kp = np.empty(len(URDF_JOINTS))
    kd = np.empty(len(URDF_JOINTS))
    for i, name in enumerate(URDF_JOINTS):
        leg = name.startswith(("left_", "right_")) and joint_kind(name) not in ("shoulder", "elbow")
        kp[i] = cfg.kp_leg if leg else cfg.kp_upper
        kd[i] = cfg.kd_leg if leg else cfg.kd_upper
        if joint_kind(name) in ("ankle_roll", "ankle_pitch"):
            kd[i] = cfg.kd_ankle
    return kp, kd


class JointPD:
    """P1 of the stand-in controller: ``torques(state, ref) -> (18,)`` N·m."""

    def __init__(self, cfg: PDConfig, model: RobotModel):
        self.kp, self.kd = pd_gains(cfg)
        self.model = model
        self.gravity = cfg.gravity_compensation

    def gravity_torques(self, state: State) -> np.ndarray:
        """τ_g (18,) that holds the posture statically on both feet, N·m."""
        m = self.model
        still = dataclasses.replace(state, dq=np.zeros_like(state.dq), base_lin_vel=np.zeros(3),
                                    base_ang_vel=np.zeros(3))
        m.update(still)
        J = m.J_corners.reshape(-1, m.M.shape[0])  # (24, 24): 8 corners × 3 rows
        h = m.h
        # base rows: J_bᵀ f = h_b  -> minimum-norm f (24,)
        Jb_T = J[:, :N_BASE].T  # (6, 24), full row rank with a foot on the ground
        # minimum-norm f = J_b (J_bᵀ J_b)⁻¹ h_b (the normal equations: a 6×6 solve instead of
        # an SVD per step: 7 µs instead of 21, same solution to 1e-15)
        f = Jb_T.T @ np.linalg.solve(Jb_T @ Jb_T.T, h[:N_BASE])
        return h[N_BASE:] - J[:, N_BASE:].T @ f

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        tau = self.kp * (ref.q0 - state.q) + self.kd * (ref.dq0 - state.dq)
        if self.gravity:
            tau = tau + self.gravity_torques(state)
        return tau

    def applied(self, tau: np.ndarray) -> None:
        """The torques the plant received (the PD has no observer: nothing to do)."""

    def reset_episode(self) -> None:
        """A new episode (the PD keeps no state)."""
