"""The controller's dynamic model (Pinocchio): Ĥ, ĥ, Ĵ of eq. 1–3.

Built from a URDF generated from the *estimated* parameters (``RobotParams``,
possibly ``.scaled(...)`` to study model error). The plant never shares state with
it: :meth:`RobotModel.update` reads only a :class:`~bipedrl.state.State`.

Floating-base form of eq. 2. The paper takes the supporting foot as the base link
and lets the model depend on the measured foot motion x_cf on the elastic pad. We
take the pelvis as a free-flyer base instead: the 6 base coordinates then carry
the foot motion x_cf (the foot's pose is a function of base pose and q), and the
measured sole forces enter through the corner Jacobians. Both forms describe the
same mechanism; the floating-base one needs no switch of the base at support
changes and never assumes the foot to be fixed (which diverges on the pad, see
``bipedrl/control/tracking.py``).

Conventions, mapped once here:

* generalized coordinates (Pinocchio): ``q_pin = [p (3), quat x y z w (4), q (18)]``
  (25,), ``v_pin = [v_loc (3), ω_loc (3), q̇ (18)]`` (24,). The joint order of the
  Pinocchio model equals :data:`~bipedrl.robot.joints.URDF_JOINTS` (checked at
  construction), so joint arrays need no permutation.
* the pelvis frame is at the pelvis centre of mass, so PyBullet's base (inertial)
  frame is Pinocchio's root joint frame; ``State`` gives the base twist in the
  WORLD frame (PyBullet's convention) while Pinocchio's free-flyer velocity is in
  the LOCAL frame: ``v_loc = Rᵀ v_world``, ``ω_loc = Rᵀ ω_world``.
* ``M`` (24, 24), ``h`` (24,): ``M v̇ + h = S P + Σ_c J_cᵀ f_c`` (eq. 1 with
  S = [0; I] selecting the 18 joint rows), ``h`` = gravity + Coriolis + centrifugal.
* corner Jacobians ``J_c`` (8, 3, 24): linear velocity of each sole corner in
  world-aligned axes (``LOCAL_WORLD_ALIGNED``), corners ordered
  [left F1..F4, right F1..F4] as ``State.corner_forces.reshape(8, 3)``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from bipedrl.jit import kernel, leaf_kernel
from bipedrl.model.kinematics import build_model
from bipedrl.robot.joints import N_JOINTS, URDF_JOINTS
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import foot_sole_offset
from bipedrl.state import FEET, State

LOCAL = pin.ReferenceFrame.LOCAL
N_BASE = 6
"""Base velocity coordinates of the free flyer."""
NV = N_BASE + N_JOINTS  # 24
NQ = 7 + N_JOINTS  # 25


class ModelError(ValueError):
    """The Pinocchio model does not match bipedrl's conventions."""


def _skew(r: np.ndarray) -> np.ndarray:
    """(…, 3) -> (…, 3, 3) cross-product matrices, ``skew(r) @ x = r × x``."""
    out = np.zeros(r.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -r[..., 2], r[..., 1]
    out[..., 1, 0], out[..., 1, 2] = r[..., 2], -r[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -r[..., 1], r[..., 0]
    return out


@leaf_kernel
def _configure(p, quat, qj, lin, ang, dq, q_out, v_out):  # pragma: no cover - compiled
    """q_pin = [p, quat/|quat|, q], v_pin = [Rᵀ v, Rᵀ ω, q̇] (R from the quaternion), in place
    (R's rows as tuples: a leaf kernel makes no array)."""
    n = math.sqrt(quat[0] ** 2 + quat[1] ** 2 + quat[2] ** 2 + quat[3] ** 2)
    x, y, z, w = quat[0] / n, quat[1] / n, quat[2] / n, quat[3] / n
    R0 = (1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w))
    R1 = (2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w))
    R2 = (2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y))
    q_out[0], q_out[1], q_out[2] = p[0], p[1], p[2]
    q_out[3], q_out[4], q_out[5], q_out[6] = x, y, z, w
    for i in range(3):
        v_out[i] = R0[i] * lin[0] + R1[i] * lin[1] + R2[i] * lin[2]
        v_out[3 + i] = R0[i] * ang[0] + R1[i] * ang[1] + R2[i] * ang[2]
    for i in range(qj.shape[0]):
        q_out[7 + i] = qj[i]
        v_out[6 + i] = dq[i]


class ModelArrays(NamedTuple):
    """The model's per-step arrays (and the constant W), views of one float array
    (:data:`MODEL_FLOATS`, :func:`model_views`): the kernels that read several of them take
    that one array (≈ 0.1 µs a step for each array argument less)."""

    M: np.ndarray  # (24, 24) Ĥ
    h: np.ndarray  # (24,) ĥ
    foot_pos: np.ndarray  # (2, 3) foot frame origins, world, m
    foot_rot: np.ndarray  # (2, 3, 3) foot orientations, world
    J_local: np.ndarray  # (2, 6, 24) foot Jacobians, foot frame
    W: np.ndarray  # (6, 12) the 4 corner forces of one foot -> its wrench (constant)


MODEL_FLOATS = NV * NV + NV + 6 + 18 + 12 * NV + 72
"""Floats of :class:`ModelArrays`' fields together, in its order."""


OFF_H = NV * NV  # where the fields of ModelArrays after M start in the buffer (h, foot_pos,
OFF_POS = OFF_H + NV  # foot_rot, J_local, W)
OFF_ROT = OFF_POS + 6
OFF_J = OFF_ROT + 18
OFF_W = OFF_J + 12 * NV


@kernel
def model_M(buf):  # pragma: no cover - compiled
    """M (24, 24) of the buffer of :func:`model_views` (each view a kernel takes is made
    alone: a reshape is a call of Numba's helper, ≈ 0.1 µs)."""
    return buf[0:OFF_H].reshape((NV, NV))


@kernel
def model_feet(buf):  # pragma: no cover - compiled
    """(foot_pos (2, 3), foot_rot (2, 3, 3)) of the buffer of :func:`model_views`."""
    return buf[OFF_POS:OFF_ROT].reshape((2, 3)), buf[OFF_ROT:OFF_J].reshape((2, 3, 3))


@kernel
def model_J(buf):  # pragma: no cover - compiled
    """J_local (2, 6, 24) of the buffer of :func:`model_views`."""
    return buf[OFF_J:OFF_W].reshape((2, 6, NV))


@kernel
def model_W(buf):  # pragma: no cover - compiled
    """W (6, 12) of the buffer of :func:`model_views`."""
    return buf[OFF_W:OFF_W + 72].reshape((6, 12))


@kernel
def model_views(buf):  # pragma: no cover - compiled
    """:class:`ModelArrays` as views of ``buf`` (:data:`MODEL_FLOATS`,)."""
    foot_pos, foot_rot = model_feet(buf)
    return ModelArrays(model_M(buf), buf[OFF_H:OFF_POS], foot_pos, foot_rot, model_J(buf),
                       model_W(buf))


@leaf_kernel
def _store(M_upper, nle, p0, R0, p1, R1, J0, J1, arrays):  # pragma: no cover - compiled
    """Pinocchio's results of a step into the model's arrays (``arrays``, the buffer of
    :func:`model_views`), in one call (copies; three calls were 1.5 µs a step more): ``M``
    the symmetric matrix whose upper triangle is that of ``M_upper`` (crba fills only the
    upper triangle), ``h`` = ``nle``, the feet's placements (p0, R0), (p1, R1) (world) into
    ``foot_pos`` (2, 3) and ``foot_rot`` (2, 3, 3), their LOCAL Jacobians J0, J1 (6, nv) into
    ``J_local`` (2, 6, nv). (M_upper, nle and the placements are views of Pinocchio's data:
    the arrays its calls return are copies of them, ≈ 0.4 µs each.)"""
    M = arrays[0:OFF_H].reshape((NV, NV))  # (the views of model_views, here: a leaf kernel
    h = arrays[OFF_H:OFF_POS]  # calls no other kernel)
    foot_pos = arrays[OFF_POS:OFF_ROT].reshape((2, 3))
    foot_rot = arrays[OFF_ROT:OFF_J].reshape((2, 3, 3))
    J_local = arrays[OFF_J:OFF_W].reshape((2, 6, NV))
    n = M_upper.shape[0]
    for i in range(n):
        h[i] = nle[i]
        for j in range(i, n):
            M[i, j] = M_upper[i, j]
            M[j, i] = M_upper[i, j]
    for r in range(3):
        foot_pos[0, r] = p0[r]
        foot_pos[1, r] = p1[r]
        for c in range(3):
            foot_rot[0, r, c] = R0[r, c]
            foot_rot[1, r, c] = R1[r, c]
    for r in range(6):
        for c in range(J0.shape[1]):
            J_local[0, r, c] = J0[r, c]
            J_local[1, r, c] = J1[r, c]


class RobotModel:
    """Pinocchio model of the biped for ``params`` (the controller's estimate).

    Call :meth:`update` once per control step; then :attr:`M`, :attr:`h`,
    :attr:`J_feet_local`, :attr:`foot_pos`, :attr:`foot_rot` hold that step's values
    (preallocated, updated in place) and :attr:`J_feet`, :attr:`J_corners`,
    :attr:`corner_pos` are derived from them on access. Cost of :meth:`update`
    on this machine: about 10 µs (one crba + nonLinearEffects and their glue).
    """

    def __init__(self, params: RobotParams | None = None, urdf_path: str | Path | None = None):
        self.params = params if params is not None else RobotParams()
        self.model = build_model(self.params, urdf_path)
        self.data = self.model.createData()
        names = tuple(self.model.names[2:])
        if names != URDF_JOINTS or self.model.nv != NV or self.model.nq != NQ:
            raise ModelError(f"Pinocchio joint order {names} differs from URDF_JOINTS")
        # The foot link frame coincides with the ankle-roll joint frame (URDF joint
        # origin rpy = 0, link frame = joint frame): Jacobians are taken at the joint.
        self.foot_joint_ids = [self.model.getJointId(f"{s}_ankle_roll") for s in FEET]
        for s, jid in zip(FEET, self.foot_joint_ids, strict=True):
            frame = self.model.frames[self.model.getFrameId(f"{s}_foot")]
            if frame.parentJoint != jid or not frame.placement.isIdentity(1e-12):
                raise ModelError(f"{s}_foot frame is not the ankle-roll joint frame")
        self.corners_in_foot = (
            self.params.sole_sensor_positions() + foot_sole_offset(self.params)
        )  # (4, 3) corner positions in the foot frame, m
        self.total_mass = float(sum(i.mass for i in self.model.inertias))
        self.gravity = -self.model.gravity.linear.copy()  # (3,) m/s², points up: [0, 0, 9.81]
        # preallocated per-step values
        self.q_pin = pin.neutral(self.model)  # (25,)
        self.v_pin = np.zeros(NV)  # (24,)
        self.arrays = np.zeros(MODEL_FLOATS)
        """The buffer whose views are M, h, foot_pos, foot_rot, J_feet_local and the constant
        W (:func:`model_views`: kernels take it for them)."""
        views = model_views(self.arrays)
        self.M = views.M  # (24, 24)
        self.h = views.h  # (24,)
        self.J_feet_local = views.J_local  # (2, 6, 24) foot Jacobians, foot frame
        self.foot_pos = views.foot_pos  # (2, 3) foot frame origins, world, m
        self.foot_rot = views.foot_rot  # (2, 3, 3) foot orientations, world
        # Live views into ``data`` (Pinocchio's vectors are sized once, at createData; each
        # ``data.oMi[j]`` / ``data.vcom[0]`` builds its proxy anew, 0.2 µs a read):
        self._foot_oMi = [self.data.oMi[j] for j in self.foot_joint_ids]  # foot placements
        (o0, o1) = self._foot_oMi
        self._placements = (o0.translation, o0.rotation, o1.translation, o1.rotation)
        """(p0, R0, p1, R1) the feet's placements (views into ``data``, as ``crba`` leaves
        them)."""
        self._M_data, self._nle_data = self.data.M, self.data.nle  # what crba, nle fill
        self.vcom = self.data.vcom[0]
        """(3,) COM velocity of the last ``centerOfMass`` with velocities on :attr:`data`,
        world, m/s (a view into ``data``)."""
        # W (6, 12): the 4 corner forces of one foot (foot axes, stacked c1x c1y c1z c2x ...)
        # -> the wrench [Σ f_c; Σ r_c × f_c] about the foot origin, foot axes (constant).
        self._W = views.W
        for c, r in enumerate(self.corners_in_foot):
            self._W[0:3, 3 * c:3 * c + 3] = np.eye(3)
            self._W[3:6, 3 * c:3 * c + 3] = _skew(r)

    # --- conventions ------------------------------------------------------------
    def configuration(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """(q_pin (25,), v_pin (24,)) of ``state``; base twist world -> local frame."""
        q, v = self.q_pin, self.v_pin
        _configure(state.base_pos, state.base_quat, state.q, state.base_lin_vel,
                   state.base_ang_vel, state.dq, q, v)  # v_loc = Rᵀ v_world, ω_loc = Rᵀ ω
        return q, v

    # --- the per-step update ------------------------------------------------------
    def update(self, state: State) -> None:
        """Compute Ĥ = M, ĥ = h and the foot Jacobians and poses at ``state`` (once per step).

        One ``crba`` in the WORLD convention (which also fills the joint Jacobians and the
        forward kinematics) and one ``nonLinearEffects``; the glue (configuration, Rᵀ of the
        base twist, symmetrizing M, the copies) is compiled (:func:`_configure`, :func:`_store`).
        :attr:`data` is left with the forward kinematics of (q, v) (``nonLinearEffects``'
        pass: the footholds q_ref reads the measured COM from it).
        """
        model, data, q, v = self.model, self.data, self.q_pin, self.v_pin
        _configure(state.base_pos, state.base_quat, state.q, state.base_lin_vel,
                   state.base_ang_vel, state.dq, q, v)  # :meth:`configuration`, in place
        pin.crba(model, data, q, pin.Convention.WORLD)  # into data.M (its upper triangle)
        pin.nonLinearEffects(model, data, q, v)  # into data.nle
        j0, j1 = self.foot_joint_ids
        _store(self._M_data, self._nle_data, *self._placements,
               pin.getJointJacobian(model, data, j0, LOCAL),
               pin.getJointJacobian(model, data, j1, LOCAL), self.arrays)

    @property
    def J_feet(self) -> np.ndarray:
        """(2, 6, 24) foot-frame Jacobians [v_origin; ω] in world axes (LOCAL_WORLD_ALIGNED)."""
        R = self.foot_rot[:, None]  # (2, 1, 3, 3)
        return (R @ self.J_feet_local.reshape(2, 2, 3, NV)).reshape(2, 6, NV)

    def J_foot(self, i: int) -> np.ndarray:
        """(6, 24) :attr:`J_feet` of foot i alone (the same products)."""
        return (self.foot_rot[i] @ self.J_feet_local[i].reshape(2, 3, NV)).reshape(6, NV)

    @property
    def corner_pos(self) -> np.ndarray:
        """(2, 4, 3) world positions of the sole corners at the last update, m."""
        return self.foot_pos[:, None, :] + self.corners_in_foot @ self.foot_rot.transpose(0, 2, 1)

    @property
    def J_corners(self) -> np.ndarray:
        """(8, 3, 24) linear Jacobians of the sole corners, world-aligned, [left 1..4, right 1..4].

        ``J_c = J_lin − [R r_c]× J_ang`` from the foot Jacobian (valid after :meth:`update`).
        """
        r = self.corners_in_foot @ self.foot_rot.transpose(0, 2, 1)  # (2, 4, 3) R r_c
        J = self.J_feet
        J_lin, J_ang = J[:, None, :3, :], J[:, None, 3:, :]  # (2, 1, 3, 24)
        return (J_lin - _skew(r) @ J_ang).reshape(8, 3, NV)

    def contact_generalized_force(self, corner_forces: np.ndarray) -> np.ndarray:
        """Σ_c J_cᵀ f_c (24,) for corner forces (2, 4, 3) in the world frame, N.

        Computed per foot in the foot frame as J_footᵀ W Rᵀ f with the constant map W from
        corner forces to the wrench about the foot origin (cheaper than 8 Jacobians).
        """
        f_loc = np.asarray(corner_forces, dtype=float).reshape(2, 4, 3) @ self.foot_rot  # Rᵀ f
        w = f_loc.reshape(2, 12) @ self._W.T  # (2, 6) wrench about each foot origin, foot axes
        return w[0] @ self.J_feet_local[0] + w[1] @ self.J_feet_local[1]

    # --- named queries ------------------------------------------------------------
    def com(self, state: State) -> np.ndarray:
        """(3,) centre of mass of the whole robot in the world, m."""
        q, _ = self.configuration(state)
        return pin.centerOfMass(self.model, self.data, q, False).copy()

    def foot_poses(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """(positions (2, 3) m, rotations (2, 3, 3)) of the foot frames [left, right], world."""
        q, _ = self.configuration(state)
        pin.forwardKinematics(self.model, self.data, q)
        pos = np.array([self.data.oMi[j].translation for j in self.foot_joint_ids])
        rot = np.array([self.data.oMi[j].rotation for j in self.foot_joint_ids])
        return pos, rot

    def corner_positions(self, state: State) -> np.ndarray:
        """(2, 4, 3) world positions of the sole corners, m."""
        pos, rot = self.foot_poses(state)
        return pos[:, None, :] + np.einsum("kij,cj->kci", rot, self.corners_in_foot)

    def forward_dynamics(self, state: State, tau: np.ndarray,
                         corner_forces: np.ndarray | None = None) -> np.ndarray:
        """v̇_pin (24,) from joint torques (18,) and corner forces (2, 4, 3): M⁻¹(S P + Jᵀf − h).

        For tests and offline use; calls :meth:`update`.
        """
        self.update(state)
        gen = np.zeros(NV)
        gen[N_BASE:] = tau
        if corner_forces is not None:
            gen += self.contact_generalized_force(corner_forces)
        return np.linalg.solve(self.M, gen - self.h)
