"""The stand-in tracking term: joint PD + gravity compensation.

    P1 = Kp (q0 − q) + Kd (q̇0 − q̇) + τ_g(q)

τ_g holds the robot's weight with both feet on the ground: from the model's
static equation h(q, 0) = Sᵀτ + J_cᵀ f, the six base rows fix the contact forces
(minimum-norm f over the eight sole corners), the joint rows then give
τ_g = h_j − J_{c,j}ᵀ f. It uses the controller's model only (never the plant).
"""

from __future__ import annotations

import numpy as np

from bipedrl.config import ControllerConfig
from bipedrl.model.dynamics import N_BASE, RobotModel
from bipedrl.robot.joints import URDF_JOINTS, joint_kind
from bipedrl.state import Reference, State


def pd_gains(cfg: ControllerConfig) -> tuple[np.ndarray, np.ndarray]:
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

    def __init__(self, cfg: ControllerConfig, model: RobotModel):
        self.kp, self.kd = pd_gains(cfg)
        self.model = model
        self.gravity = cfg.gravity_compensation

    def gravity_torques(self, state: State) -> np.ndarray:
        """τ_g (18,) that holds the posture statically on both feet, N·m."""
        m = self.model
        still = State(t=state.t, q=state.q, dq=np.zeros_like(state.dq), base_pos=state.base_pos,
                      base_quat=state.base_quat, base_lin_vel=np.zeros(3),
                      base_ang_vel=np.zeros(3), sole_forces=state.sole_forces,
                      corner_points=state.corner_points, corner_forces=state.corner_forces)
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
