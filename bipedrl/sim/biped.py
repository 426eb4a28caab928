"""The plant: the "real" biped in PyBullet, behind a narrow interface.

It implements :class:`bipedrl.sim.base.Plant`; nothing outside ``bipedrl.sim`` imports
pybullet. The loop gets a :class:`~bipedrl.state.State` from :meth:`Biped.sense` and sends
torques with :meth:`Biped.apply`; controllers never see the simulator.

PyBullet settings that matter (each was a silent trap):

* ``URDF_USE_INERTIA_FROM_FILE``: otherwise PyBullet recomputes inertias from the
  collision shapes.
* link and joint damping set to zero: PyBullet's default link damping (0.04) is a
  hidden viscous force.
* the default velocity motors are switched off (VELOCITY_CONTROL with force 0)
  before TORQUE_CONTROL, and torques are sent every step (PyBullet clears them).
* link states are read with ``computeForwardKinematics=1`` so positions are those
  of the current step, not of the previous one.

Ground: a large box whose top face is the plane through the world origin with
rotation ``R_gw`` (ground→world): γ1 about the world y axis (uphill in +x for
γ1 > 0), then γ2 about the world x axis (rising towards +y for γ2 > 0). A height step
under one footstep (``block``, :mod:`bipedrl.sim.ground`) is part of the ground body and of
the pads' law (each corner on its own level).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from bipedrl.jit import leaf_kernel
from bipedrl.robot.frames import ground_rotation, matrix_to_quat, quat_to_matrix
from bipedrl.robot.joints import URDF_JOINTS
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import foot_sole_offset, write_urdf
from bipedrl.sim.base import TerrainConfig
from bipedrl.sim.bullet import apply_corner_forces, new_world
from bipedrl.sim.footpad import ContactConfig, Pad
from bipedrl.sim.ground import Block
from bipedrl.sim.legged import PadBiped
from bipedrl.state import FEET, InitialState, State


@leaf_kernel
def _corner_kernel(fl, fr, corners, p, v):  # pragma: no cover - compiled
    """Corner positions and velocities (2, 4, 3), world, into ``p`` and ``v``: p = o + R r,
    v = v_com + ω × (p − c) (numpy form: ``tests/reference_kernels.py``).

    fl, fr: PyBullet's link states of the left and right foot as it returns them (tuples:
    [0] the COM, [4] the frame origin, [5] the orientation x, y, z, w, [6] the COM velocity,
    [7] the angular velocity; the same floats as the rows of ``kin``, passed without the
    (8, 3) array the numpy form takes, which cost 1.7 µs a step to build); corners (4, 3)."""
    for s in range(2):
        ls = fl if s == 0 else fr
        (ox, oy, oz), (x, y, z, w), (cx, cy, cz) = ls[4], ls[5], ls[0]
        (vx, vy, vz), (wx, wy, wz) = ls[6], ls[7]
        R00, R01, R02 = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
        R10, R11, R12 = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
        R20, R21, R22 = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
        for c in range(4):
            rx, ry, rz = corners[c, 0], corners[c, 1], corners[c, 2]
            px = ox + R00 * rx + R01 * ry + R02 * rz
            py = oy + R10 * rx + R11 * ry + R12 * rz
            pz = oz + R20 * rx + R21 * ry + R22 * rz
            p[s, c, 0], p[s, c, 1], p[s, c, 2] = px, py, pz
            dx, dy, dz = px - cx, py - cy, pz - cz
            v[s, c, 0] = vx + wy * dz - wz * dy
            v[s, c, 1] = vy + wz * dx - wx * dz
            v[s, c, 2] = vz + wx * dy - wy * dx


class Biped(PadBiped):
    """The PyBullet biped on (possibly inclined) ground, with its sole sensors.

    ``payload_kg`` is added to the upper trunk of the simulated robot only (unknown to the
    controller's model); ``seed`` seeds the sensor noise; ``block``: a height step of the
    ground, ground frame (:func:`bipedrl.sim.ground.footstep_block` under a footstep)."""

    def __init__(self, params: RobotParams, contact: ContactConfig, terrain: TerrainConfig,
                 dt: float, urdf_dir: str, payload_kg: float = 0.0, seed: int = 0,
                 gui: bool = False, block: Block | None = None):
        import pybullet as pb  # lazily: nothing outside bipedrl.sim imports pybullet

        self.pb = pb
        self.params = params
        self.contact = contact
        self.dt = dt
        self.rng = np.random.default_rng(seed)
        self.R_gw = ground_rotation(terrain.slope_x_deg, terrain.slope_y_deg)
        self.normal = tuple(self.R_gw[:, 2].tolist())  # ground normal n, world (floats)
        self.block = block if block is not None and block.height != 0.0 else None
        self.cid, self.grounds = new_world(pb, dt, self.R_gw, gui=gui,
                                           ground_rgba=[0.55, 0.6, 0.55, 1], mu=contact.mu,
                                           block=self.block)
        self.ground = self.grounds[0]  # the slab under all (the others: the height step)
        c = self.cid

        if payload_kg:  # in the plant's URDF, unknown to the controller's model
            ut = params.links["upper_trunk"]
            params = replace(params, links={**params.links, "upper_trunk": replace(
                ut, mass=ut.mass + payload_kg)})
            self.params = params
        self.urdf_path = write_urdf(params, f"{urdf_dir}/plant.urdf")
        self.robot = pb.loadURDF(str(self.urdf_path), [0, 0, 1.5],
                                 flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=c)
        self.n_links = pb.getNumJoints(self.robot, physicsClientId=c)
        index = {pb.getJointInfo(self.robot, i, physicsClientId=c)[1].decode(): i
                 for i in range(self.n_links)}
        self.link_names = ["pelvis"] + [
            pb.getJointInfo(self.robot, i, physicsClientId=c)[12].decode()
            for i in range(self.n_links)
        ]
        self.joint_ids = [index[n] for n in URDF_JOINTS]  # URDF order -> pybullet index
        self.foot_ids = [index[f"{s}_ankle_roll"] for s in FEET]  # child link = foot
        for link in range(-1, self.n_links):
            pb.changeDynamics(self.robot, link, linearDamping=0.0, angularDamping=0.0,
                              jointDamping=0.0, lateralFriction=contact.mu, restitution=0.0,
                              physicsClientId=c)
        pb.setJointMotorControlArray(self.robot, self.joint_ids, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * len(self.joint_ids), physicsClientId=c)
        masses = np.array([pb.getDynamicsInfo(self.robot, i, physicsClientId=c)[0]
                           for i in range(-1, self.n_links)])
        self.mass = float(masses.sum())
        self._mass_fraction = masses / self.mass  # (L,) base first
        self._all_links = list(range(self.n_links))

        # Sole corners in the foot frame (sensor positions F1..F4 shifted to the sole).
        self.corners_foot = params.sole_sensor_positions() + foot_sole_offset(params)  # (4, 3)
        self.pad = None
        if contact.kind == "footpad":
            self.pad = Pad(contact, dt, self.R_gw, self.block)  # ContactConfig: the pad's params
            for f in self.foot_ids:
                for g in self.grounds:
                    pb.setCollisionFilterPair(self.robot, g, f, -1, 0, physicsClientId=c)
        self._tau = np.zeros(len(self.joint_ids))
        self._corner_f = np.zeros((2, 4, 3))
        self._normal_f = np.zeros((2, 4))
        self.t = 0.0
        self._k = 0  # steps since reset; t = k·dt exactly

    # ------------------------------------------------------------------ set-up
    def reset(self, init: InitialState, pivot: np.ndarray | None = None,
              sink: float = 0.0, tilt: tuple[float, float] = (0.0, 0.0)) -> None:
        """Put the robot in ``init`` (planned on flat ground), rotated with the ground about
        ``pivot`` (world point on the flat ground, default the origin) so the feet lie on the
        inclined plane, pushed ``sink`` m into it and tilted by ``tilt`` (rad about the ground's
        x and y axes, the pad's rocking at equilibrium, see :meth:`preload`)."""
        pb, c = self.pb, self.cid
        R, place = self.placement(pivot, sink, tilt)
        pos = place(init.base_pos)
        rot = R @ quat_to_matrix(init.base_quat)
        pb.resetBasePositionAndOrientation(self.robot, pos.tolist(), matrix_to_quat(rot).tolist(),
                                           physicsClientId=c)
        pb.resetBaseVelocity(self.robot, (R @ init.base_lin_vel).tolist(),
                             (R @ init.base_ang_vel).tolist(), physicsClientId=c)
        for j, qi, dqi in zip(self.joint_ids, init.q, init.dq, strict=True):
            pb.resetJointState(self.robot, j, float(qi), float(dqi), physicsClientId=c)
        self.t = 0.0
        self._k = 0
        self._corner_f = np.zeros((2, 4, 3))
        self._normal_f = np.zeros((2, 4))
        self._pending = False
        if self.pad is not None:
            if self.block is not None:  # each corner starts on the ground under it
                self._read_links()
                self.pad.reset(self.corner_kinematics()[0])
            else:
                self.pad.reset()

    def sole_pose_in_base(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Sole-origin pose (p, R) of each foot in the pelvis frame at joint angles ``q``."""
        pb, c = self.pb, self.cid
        pb.resetBasePositionAndOrientation(self.robot, [0, 0, 0], [0, 0, 0, 1], physicsClientId=c)
        for j, qi in zip(self.joint_ids, q, strict=True):
            pb.resetJointState(self.robot, j, float(qi), 0.0, physicsClientId=c)
        out = []
        for f in self.foot_ids:
            s = pb.getLinkState(self.robot, f, computeForwardKinematics=1, physicsClientId=c)
            Rf = quat_to_matrix(np.array(s[5]))
            out.append((np.array(s[4]) + Rf @ foot_sole_offset(self.params), Rf))
        return out

    # ------------------------------------------------------------------ loop
    def _read_links(self) -> None:
        """The feet's link states (this step's forward kinematics) for the sensors and the
        pad, and the base pose. The other links are read only on demand (:meth:`com`,
        :meth:`link_frames`): the recorder derives the COM and /tf from the base pose and the
        joint angles with the plant's URDF, off the control step."""
        pb, r, c = self.pb, self.robot, self.cid  # (per-step calls: arguments by position,
        # computeLinkVelocity=1, computeForwardKinematics=1, physicsClientId: parsing the
        # keywords took 0.2 µs a call)
        self._feet = pb.getLinkStates(r, self.foot_ids, 1, 1, c)
        self._base = pb.getBasePositionAndOrientation(r, c)

    def _read_all_links(self) -> list:
        return self.pb.getLinkStates(self.robot, self._all_links, computeForwardKinematics=1,
                                     physicsClientId=self.cid)

    def sense(self) -> State:
        """Read the sensors (the controller's only view of the plant).

        On the footpad the sole forces are those the pads exert at THIS state, which are also
        the forces applied during the next :meth:`step` (a force sensor reads the present
        load; forces one step old made the computed-torque law fall, see issue 5). On rigid
        contact they are PyBullet's contact forces of the last step."""
        pb, c, r = self.pb, self.cid, self.robot
        js = zip(*pb.getJointStates(r, self.joint_ids, c), strict=True)  # (c: physicsClientId)
        qdq = np.empty((len(self.joint_ids), 2))  # (18, 2): the angles, the velocities
        qdq[:, 0] = next(js)
        qdq[:, 1] = next(js)  # (filled from the two tuples: half the time of a nested list)
        lin, ang = pb.getBaseVelocity(r, c)
        self._read_links()
        points, vel = self.corner_kinematics()
        normal = self._sole_sensors(points, vel)
        pos, quat = self._base
        base = np.array(pos + quat + lin + ang)  # (13,) position, orientation, velocities
        # the force arrays are fresh each step (pad_forces / contact read), no copy needed
        return State(t=self.t, q=qdq[:, 0], dq=qdq[:, 1], base_pos=base[0:3],
                     base_quat=base[3:7], base_lin_vel=base[7:10], base_ang_vel=base[10:13],
                     sole_forces=normal, corner_points=points, corner_forces=self._corner_f)

    def corner_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions and velocities (2, 4, 3) of the sole corners, from the link states
        of the last :meth:`_read_links`: p = o + R r, v = v_com + ω × (p − p_com) (PyBullet's
        link velocity is that of the link's centre of mass). Compiled: :func:`_corner_kernel`
        (the numpy form: ``tests/reference_kernels.py``). Both arrays are new each call
        (the positions go into the State)."""
        fl, fr = self._feet
        p, v = np.empty((2, 4, 3)), np.empty((2, 4, 3))
        _corner_kernel(fl, fr, self.corners_foot, p, v)
        return p, v

    def send(self) -> None:
        """Hand this step's inputs to PyBullet: the joint torques of :meth:`apply` and, on
        the footpad, the pad forces of the last :meth:`sense` (evaluated now if it was not
        called)."""
        pb, c = self.pb, self.cid
        pb.setJointMotorControlArray(self.robot, self.joint_ids, pb.TORQUE_CONTROL,
                                     forces=self._tau.tolist(), physicsClientId=c)
        if self.pad is not None:
            if not self._pending:  # step() without sense(): evaluate the pads now
                self._read_links()
                p, v = self.corner_kinematics()
                self._corner_f, self._normal_f = self.pad.forces(p, v)
                self._points = p
            self.apply_pad_forces(self._points, self._corner_f, self._normal_f)
            self._pending = False

    def advance(self) -> None:
        """One PyBullet step of dt (with the inputs :meth:`send` gave); reads the rigid
        contact forces after it."""
        self.pb.stepSimulation(self.cid)  # (physicsClientId)
        if self.pad is None:
            self._read_rigid_contacts()
        self._k += 1
        self.t = self._k * self.dt

    def bare_step_us(self, tau: np.ndarray, n: int) -> float:
        """µs per step of what a plain PyBullet user pays anyway: ``n`` times the torques
        ``tau`` and one ``stepSimulation``, nothing else (no pads, no sensing): the bench's
        reference (meaningful on rigid contact)."""
        import time

        pb, c, r, ids = self.pb, self.cid, self.robot, self.joint_ids
        forces = np.asarray(tau, float).tolist()
        pb.setJointMotorControlArray(r, ids, pb.TORQUE_CONTROL, forces=forces, physicsClientId=c)
        t0 = time.perf_counter()
        for _ in range(n):
            pb.setJointMotorControlArray(r, ids, pb.TORQUE_CONTROL, forces=forces,
                                         physicsClientId=c)
            pb.stepSimulation(physicsClientId=c)
        return (time.perf_counter() - t0) / max(n, 1) * 1e6

    def apply_pad_forces(self, p: np.ndarray, f: np.ndarray, fn: np.ndarray) -> None:
        """Apply the pad's corner forces f (2, 4, 3) at the corners p (2, 4, 3), world, where
        the pad pushes (fn > 0)."""
        apply_corner_forces(self.pb, self.cid, self.robot, self.foot_ids, f, p, fn)

    def _read_rigid_contacts(self) -> None:
        f = np.zeros((2, 4, 3))
        fn = np.zeros((2, 4))
        pts = self._ground_contacts()
        feet = [cp for cp in pts if cp[3] in self.foot_ids]
        if feet:
            self._read_links()
            corners, _ = self.corner_kinematics()
            n = self.R_gw[:, 2]
            for cp in feet:
                i = self.foot_ids.index(cp[3])
                d = corners[i] - cp[5]
                k = int(np.argmin(np.einsum("ij,ij->i", d, d)))
                force = (cp[9] * np.array(cp[7]) + cp[10] * np.array(cp[11])
                         + cp[12] * np.array(cp[13]))
                f[i, k] += force
                fn[i, k] += float(force @ n)
        self._corner_f, self._normal_f = f, fn

    def push(self, link: str, force: np.ndarray, point_local: np.ndarray) -> None:
        """Apply ``force`` (world, N) at ``point_local`` (link frame, m) for the next step."""
        pb, c = self.pb, self.cid
        idx = self.link_names.index(link) - 1
        if idx < 0:
            pos, quat = pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)
        else:
            s = pb.getLinkState(self.robot, idx, computeForwardKinematics=1, physicsClientId=c)
            pos, quat = s[4], s[5]
        world = np.array(pos) + quat_to_matrix(np.array(quat)) @ np.asarray(point_local, float)
        pb.applyExternalForce(self.robot, idx, list(map(float, force)), world.tolist(),
                              pb.WORLD_FRAME, physicsClientId=c)

    # ------------------------------------------------------------------ queries
    def link_frames(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Names, positions (L, 3) and quaternions (L, 4) of every link frame, world."""
        ls = self._read_all_links()
        base = self.pb.getBasePositionAndOrientation(self.robot, physicsClientId=self.cid)
        P = np.array([base[0]] + [s[4] for s in ls])
        Q = np.array([base[1]] + [s[5] for s in ls])
        return self.link_names, P, Q

    def com(self) -> np.ndarray:
        """Whole-body centre of mass, world, m."""
        base = self.pb.getBasePositionAndOrientation(self.robot, physicsClientId=self.cid)
        P = np.array([base[0]] + [s[0] for s in self._read_all_links()])  # (L, 3) link COMs
        return self._mass_fraction @ P

    def non_foot_contact(self) -> bool:
        """True when any body other than the feet touches the ground."""
        return any(cp[3] not in self.foot_ids for cp in self._ground_contacts())

    def _ground_contacts(self) -> list:
        """PyBullet's contact points of the robot with the ground's bodies."""
        pb, r, c = self.pb, self.robot, self.cid
        if len(self.grounds) == 1:
            return list(pb.getContactPoints(r, self.ground, physicsClientId=c))
        return [cp for g in self.grounds for cp in pb.getContactPoints(r, g, physicsClientId=c)]

    def close(self) -> None:
        if self.pb.isConnected(self.cid):
            self.pb.disconnect(self.cid)
