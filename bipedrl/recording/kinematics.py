"""Forward kinematics of the plant's own URDF for the recorder (Pinocchio, off the loop).

The control loop records the base pose and the joint angles only; the writer process turns
them into the whole-body centre of mass (``com_*`` columns) and the ``/tf`` frames of every
link, with a Pinocchio model of the very URDF the plant loaded (the exact parameters, the
payload included), so the 1 kHz loop does not read every link state from PyBullet.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin


class BodyKinematics:
    """COM and link frames of ``urdf`` (floating base) for rows of base pose + joints."""

    def __init__(self, urdf: str | Path, link_names: list[str]):
        self.model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
        self.data = self.model.createData()
        self.fids = [self.model.getFrameId(n, pin.FrameType.BODY) for n in link_names]
        self.q = pin.neutral(self.model)

    def _set(self, base_pos: np.ndarray, base_quat: np.ndarray, q: np.ndarray) -> np.ndarray:
        x = self.q
        x[0:3] = base_pos
        x[3:7] = base_quat / np.linalg.norm(base_quat)
        x[7:] = q
        return x

    def com(self, base_pos: np.ndarray, base_quat: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(n, 3) centre of mass, world, m, for rows (n, 3), (n, 4) xyzw, (n, 18)."""
        out = np.empty((len(q), 3))
        for k in range(len(q)):
            out[k] = pin.centerOfMass(self.model, self.data,
                                      self._set(base_pos[k], base_quat[k], q[k]), False)
        return out

    def frames(self, base_pos: np.ndarray, base_quat: np.ndarray, q: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """(n, L, 3) positions and (n, L, 4) quaternions xyzw of the link frames, world."""
        n, L = len(q), len(self.fids)
        P, Q = np.empty((n, L, 3)), np.empty((n, L, 4))
        for k in range(n):
            pin.framesForwardKinematics(self.model, self.data,
                                        self._set(base_pos[k], base_quat[k], q[k]))
            for i, fid in enumerate(self.fids):
                M = self.data.oMf[fid]
                P[k, i] = M.translation
                Q[k, i] = pin.Quaternion(M.rotation).coeffs()
        return P, Q
