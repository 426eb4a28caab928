"""Rotations: the one place bipedrl converts quaternions and matrices, and builds the ground.

Quaternions are (x, y, z, w), PyBullet's and Pinocchio's coefficient order. The compiled
kernels that need a rotation inside a loop (``sim/biped._corner_kernel``) write the same
formula out; ``tests/test_kernels.py`` checks them against :func:`quat_to_matrix`.
"""

from __future__ import annotations

import math

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(…, 4) quaternions x, y, z, w -> (…, 3, 3) rotation matrices (unit quaternions)."""
    x, y, z, w = np.moveaxis(np.asarray(q, float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix -> (x, y, z, w), w >= 0 (Shepperd's method)."""
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s,
                      (R[1, 0] - R[0, 1]) / s, 0.25 * s])
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = np.zeros(4)
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
        q[3] = (R[k, j] - R[j, k]) / s
    return q if q[3] >= 0 else -q


def rot_x(a: float) -> np.ndarray:
    """(3, 3) rotation by ``a`` rad about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """(3, 3) rotation by ``a`` rad about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def ground_rotation(slope_x_deg: float, slope_y_deg: float) -> np.ndarray:
    """R_gw (3, 3): ground frame -> world; ground z is its normal. γ1 = ``slope_x_deg`` about
    the world y axis (uphill in +x for γ1 > 0), then γ2 = ``slope_y_deg`` about the world x
    axis (rising towards +y for γ2 > 0)."""
    g1, g2 = np.radians(slope_x_deg), np.radians(slope_y_deg)
    # Rotation about y by -γ1 maps x to (cos γ1, 0, sin γ1): uphill forward.
    ry = np.array([[np.cos(g1), 0, -np.sin(g1)], [0, 1, 0], [np.sin(g1), 0, np.cos(g1)]])
    # Rotation about x by +γ2 maps y to (0, cos γ2, sin γ2): rising to the left.
    rx = np.array([[1, 0, 0], [0, np.cos(g2), -np.sin(g2)], [0, np.sin(g2), np.cos(g2)]])
    return rx @ ry


def up_axis(quat: np.ndarray) -> tuple[float, float, float]:
    """The body z axis in the world (third column of the rotation of ``quat`` x, y, z, w), in
    Python floats (the fall check calls it every step)."""
    x, y, z, w = quat.tolist()
    return (2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y))


__all__ = ["ground_rotation", "matrix_to_quat", "quat_to_matrix", "rot_x", "rot_y", "up_axis"]
