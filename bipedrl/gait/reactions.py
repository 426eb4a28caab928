"""Nominal ground reactions of a nominal motion, off-line from the multibody model.

* Total ground wrench: the 6 base rows of Pinocchio's RNEA of the floating-base motion
  (q, v, a) are the wrench the ground must exert on the robot, at the base origin in
  the base frame; we express it in the world frame about the world origin, [F; M].
* ZMP on the flat ground z = 0: M_p = M_o − p × F with M_p,x = M_p,y = 0 gives
  p_x = −M_o,y / F_z, p_y = M_o,x / F_z.
* Split between the feet (documented choice): foot i carries the share s_i of F and of
  the yaw moment (s_L = w_L, the weight of the planned ZMP transfer, s_R = 1 − w_L), and
  its centre of pressure is its planned ZMP point a_i shifted by the model's ZMP error
  e = p − p_ref, so that Σ s_i c_i = p: the two foot wrenches add up exactly to the
  total wrench.
* Sole sensors F_i⁰ (Fig. 3a): four equal linear springs under a rigid sole deflect
  in a plane, F_k = α + β x_k + γ y_k; α, β, γ from Σ F_k = F_z, Σ y_k F_k = M_x,
  −Σ x_k F_k = M_y (moments about the sole origin).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def ground_wrench(model: pin.Model, data: pin.Data, qf: np.ndarray, vf: np.ndarray,
                  af: np.ndarray) -> np.ndarray:
    """(M, 6) total ground wrench [F; M] about the world origin, world frame, N, N·m.

    ``qf`` (M, nq), ``vf``/``af`` (M, nv): Pinocchio free-flyer configuration, velocity
    and acceleration (base twist in the base frame).
    """
    out = np.empty((qf.shape[0], 6))
    for k in range(qf.shape[0]):
        tau = pin.rnea(model, data, qf[k], vf[k], af[k])
        R = pin.Quaternion(qf[k, 6], *qf[k, 3:6]).toRotationMatrix()  # w, x, y, z
        F = R @ tau[:3]
        out[k, :3] = F
        out[k, 3:] = R @ tau[3:6] + np.cross(qf[k, :3], F)
    return out


def zmp_from_wrench(W: np.ndarray) -> np.ndarray:
    """(M, 2) ZMP on the ground z = 0 of wrenches (M, 6) about the world origin, m."""
    return np.stack([-W[:, 4] / W[:, 2], W[:, 3] / W[:, 2]], axis=1)


def moment_about(W: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(M, 3) moment of wrenches W (M, 6) about ground points p (M, 2), N·m."""
    p3 = np.concatenate([p, np.zeros((p.shape[0], 1))], axis=1)
    return W[:, 3:] - np.cross(p3, W[:, :3])


def split_wrench(W: np.ndarray, zmp: np.ndarray, zmp_ref: np.ndarray, w_left: np.ndarray,
                 zmp_points: np.ndarray, feet: np.ndarray) -> np.ndarray:
    """(M, 2, 6) wrench of [left, right] foot at its sole origin, world frame.

    ``W`` (M, 6) total wrench about the origin, ``zmp`` (M, 2) its ZMP, ``zmp_ref`` (M, 2)
    the planned ZMP, ``w_left`` (M,), ``zmp_points`` (M, 2, 2) planned ZMP point of each
    foot, ``feet`` (M, 2, 3) sole origins.
    """
    share = np.stack([w_left, 1.0 - w_left], axis=1)  # (M, 2)
    e = zmp - zmp_ref  # (M, 2)
    mz = moment_about(W, zmp)[:, 2]  # (M,)
    out = np.zeros((W.shape[0], 2, 6))
    for i in range(2):
        F = share[:, i, None] * W[:, :3]
        cop = np.concatenate([zmp_points[:, i] + e, np.zeros((W.shape[0], 1))], axis=1)
        M = np.cross(cop - feet[:, i], F)
        M[:, 2] += share[:, i] * mz
        out[:, i, :3], out[:, i, 3:] = F, M
    return out


def spring_distribution(sensors: np.ndarray) -> np.ndarray:
    """(4, 3) matrix D with [F_1..F_4] = D [F_z, M_x, M_y] for a rigid sole on 4 equal springs.

    ``sensors`` (4, 3): sensor positions in the sole frame (only x, y used).
    """
    x, y = sensors[:, 0], sensors[:, 1]
    Phi = np.stack([np.ones(4), x, y], axis=1)  # (4, 3): F = Φ [α, β, γ]
    S = np.stack([np.ones(4), y, -x], axis=0)  # (3, 4): [F_z, M_x, M_y] = S F
    return Phi @ np.linalg.inv(S @ Phi)


def sole_forces(wrench: np.ndarray, sensors: np.ndarray) -> np.ndarray:
    """(..., 4) sensor forces F_i⁰ from sole-origin wrenches (..., 6) of flat feet, N."""
    D = spring_distribution(sensors)
    b = np.stack([wrench[..., 2], wrench[..., 3], wrench[..., 4]], axis=-1)  # (..., 3)
    return b @ D.T
