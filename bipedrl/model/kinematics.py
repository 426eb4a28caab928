"""The one Pinocchio model builder and the body's kinematics (forward kinematics, COM).

:func:`build_model` turns robot parameters (or a URDF file, e.g. the plant's own with its
payload) into a free-flyer Pinocchio model; :class:`~bipedrl.model.dynamics.RobotModel`
(the controller's dynamics), the gait planner and the recorder all build theirs here.
:class:`BodyModel` adds what the planner and the recorder need: configurations of an
upright base, the centre of mass and the link frames of whole trajectories.

Pinocchio's joint order equals :data:`bipedrl.robot.joints.URDF_JOINTS` (``RobotModel``
checks it); configurations are [base position (3), base quaternion x, y, z, w (4), joints].
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pinocchio as pin

from bipedrl.robot.joints import URDF_JOINTS
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import write_urdf


def build_model(params: RobotParams | None = None, urdf: str | Path | None = None) -> pin.Model:
    """Free-flyer Pinocchio model of ``urdf`` or, without one, of the URDF of ``params``."""
    if urdf is not None:
        return pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    with tempfile.TemporaryDirectory() as d:
        path = write_urdf(params if params is not None else RobotParams(), Path(d) / "model.urdf")
        return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())


class BodyModel:
    """Pinocchio free-flyer model of the robot and the URDF ↔ Pinocchio index maps."""

    def __init__(self, params: RobotParams | None = None, urdf: str | Path | None = None):
        self.model = build_model(params, urdf)
        self.data = self.model.createData()
        ids = [self.model.getJointId(n) for n in URDF_JOINTS]
        self.iq = np.array([self.model.joints[i].idx_q for i in ids])  # (18,)
        self.iv = np.array([self.model.joints[i].idx_v for i in ids])  # (18,)
        self._x = pin.neutral(self.model)

    # --- trajectories of an upright base (the gait planner) ---------------------------------
    def q_full(self, base_pos: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(M, nq) Pinocchio configurations for an upright base at ``base_pos`` (M, 3)."""
        qf = np.zeros((q.shape[0], self.model.nq))
        qf[:, :3] = base_pos
        qf[:, 6] = 1.0  # quaternion x, y, z, w = 0, 0, 0, 1
        qf[:, self.iq] = q
        return qf

    def v_full(self, base_lin: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """(M, nv) velocities (or accelerations) of a non-rotating base."""
        vf = np.zeros((dq.shape[0], self.model.nv))
        vf[:, :3] = base_lin
        vf[:, self.iv] = dq
        return vf

    def com(self, qf: np.ndarray) -> np.ndarray:
        """(M, 3) centre of mass of configurations ``qf`` (M, nq), m."""
        return np.array([pin.centerOfMass(self.model, self.data, qk) for qk in qf])

    # --- recorded rows: base pose + joints (the recorder) ------------------------------------
    def com_rows(self, base_pos: np.ndarray, base_quat: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(n, 3) centre of mass, world, m, for rows (n, 3), (n, 4) xyzw, (n, 18)."""
        X = self._configs(base_pos, base_quat, q)
        out = np.empty((len(q), 3))
        for k in range(len(q)):
            out[k] = pin.centerOfMass(self.model, self.data, X[k], False)
        return out

    def _configs(self, base_pos: np.ndarray, base_quat: np.ndarray,
                 q: np.ndarray) -> np.ndarray:
        """(n, nq) configurations of rows: base position, unit quaternion, joints."""
        X = np.tile(self._x, (len(q), 1))
        X[:, 0:3] = base_pos
        # np.linalg.norm of a vector is sqrt(x.dot(x)); along an axis it rounds differently
        norm = np.array([math.sqrt(x.dot(x)) for x in base_quat]).reshape(-1, 1)
        X[:, 3:7] = base_quat / norm
        X[:, self.iq] = q
        return X

    def frames_rows(self, names: list[str], base_pos: np.ndarray, base_quat: np.ndarray,
                    q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n, L, 3) positions and (n, L, 4) quaternions xyzw of the body frames ``names``,
        world, for rows of base pose + joints."""
        fids = [self.model.getFrameId(n, pin.FrameType.BODY) for n in names]
        n, L = len(q), len(fids)
        P, Q = np.empty((n, L, 3)), np.empty((n, L, 4))
        X = self._configs(base_pos, base_quat, q)
        oMf = self.data.oMf
        for k in range(n):
            pin.framesForwardKinematics(self.model, self.data, X[k])
            # one call a frame (translation, then quaternion xyzw: the bits of
            # pin.Quaternion(M.rotation), a third of the time of reading them apart)
            A = np.array([pin.SE3ToXYZQUAT(oMf[fid]) for fid in fids]).reshape(L, 7)
            P[k], Q[k] = A[:, :3], A[:, 3:]
        return P, Q
