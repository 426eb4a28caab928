"""The plant on the second engine: the same biped in MuJoCo (issue 29), behind the same interface.

:class:`MujocoBiped` implements :class:`bipedrl.sim.base.LeggedPlant` like
:class:`bipedrl.sim.biped.Biped` and is chosen by ``sim=mujoco``. This module is the only one
that imports ``mujoco`` (an import-linter contract); ``experiment/build.py`` imports it only
for a MuJoCo run, so a PyBullet run never loads MuJoCo (and a MuJoCo run never loads PyBullet).

What is the same as on PyBullet, by construction:

* the robot: the generated URDF of Table 1 (:func:`bipedrl.robot.urdf.write_urdf`, payload
  included), read by MuJoCo's own URDF parser with ``fusestatic="false"`` (the head stays a
  body, so every link of PyBullet's ``link_names`` exists) and a free joint added on the
  pelvis. Masses and inertias are those of the file (``tests/test_mujoco.py`` checks them
  and the mass matrix against Pinocchio);
* the elastic footpad: the same :class:`bipedrl.sim.footpad.Pad` evaluated at the same
  instant (the state at the start of the step), its corner forces summed per foot into one
  wrench about the foot's centre of mass in ``xfrc_applied``; the soles' own collision is
  off (the corner spheres collide with nothing), as on PyBullet;
* the ground: a plane through the origin with normal n = R_gw[:, 2] (PyBullet: the top face
  of a 100 m box) and the height step's boxes of :func:`bipedrl.sim.ground.ground_boxes`;
* joint torques straight into ``qfrc_applied`` (no actuator model, no limit beyond the
  controller's saturation), no joint damping, friction or armature, the URDF's joint limits;
  gravity 9.81 m/s², one semi-implicit Euler step of ``dt`` (PyBullet's integrator).

What is MuJoCo's own: the contacts of the other bodies with the ground (a knee or the trunk
in a fall; soft constraints, default solref/solimp), ``contact=rigid`` on the corner spheres,
and the joint limits (soft constraints, where PyBullet's are hard). The robot's bodies do not
collide with each other (PyBullet's default for one multibody).

The step is MuJoCo's ``mj_step1`` / ``mj_step2`` split: :meth:`sense` runs ``mj_step1`` (the
kinematics, velocities and collisions of the current state) once per state, the pad forces are
evaluated on it, and :meth:`advance` runs ``mj_step2`` (dynamics and integration) with them.
Together the two are exactly one ``mj_step`` (Euler integrator).

Velocities: MuJoCo's free joint velocity is the world-frame linear velocity of the pelvis
frame origin and the angular velocity in the pelvis frame; :class:`~bipedrl.state.State`
wants both in the world frame (the pelvis frame is its centre of mass, as on PyBullet).
"""

from __future__ import annotations

import time
from dataclasses import replace

import mujoco
import numpy as np

from bipedrl.jit import kernel
from bipedrl.robot.frames import ground_rotation, matrix_to_quat, quat_to_matrix
from bipedrl.robot.joints import URDF_JOINTS
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import foot_sole_offset, urdf_link_names, write_urdf
from bipedrl.sim.base import GROUND_HALF, TerrainConfig
from bipedrl.sim.bullet import GRAVITY
from bipedrl.sim.footpad import ContactConfig, Pad
from bipedrl.sim.ground import Block, ground_boxes
from bipedrl.sim.legged import PadBiped
from bipedrl.state import FEET, InitialState, State

ROBOT_GROUP = 1
"""contype bit of the robot's geoms (conaffinity 0: they never collide with each other)."""
GROUND_GROUP = 1
"""conaffinity bit of the ground's geoms (contype 0)."""
GHOST_MASS = 1e-9
"""kg, given to the massless intermediate links of the URDF (hip roll/yaw, waist): MuJoCo
refuses a moving body of zero mass (mjMINVAL); 6 of them add 6e-9 kg to 78.66 kg."""
GHOST_INERTIA = 1e-12
"""kg·m², the same links' principal moments (their COM on the joint axes)."""


def _wxyz(q_xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = q_xyzw
    return np.array([w, x, y, z])


def build_model(urdf_text: str, dt: float, R_gw: np.ndarray, mu: float, footpad: bool,
                block: Block | None, timeconst: float = 0.02) -> mujoco.MjModel:
    """The MuJoCo model of the robot of ``urdf_text`` with a free pelvis on the ground of
    ``R_gw`` (and ``block``); ``footpad``: the soles' corner spheres collide with nothing;
    ``timeconst``: every contact's solref time constant, s (damping ratio 1)."""
    opts = ('<mujoco><compiler fusestatic="false" discardvisual="true" '
            'balanceinertia="false" angle="radian"/></mujoco></robot>')
    spec = mujoco.MjSpec.from_string(urdf_text.replace("</robot>", opts))
    spec.option.timestep = dt
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    pelvis = spec.body("pelvis")
    pelvis.add_freejoint(name="root")
    for body in spec.bodies:
        if body.name != "world" and body.mass == 0.0:  # the massless hip and waist links
            body.mass = GHOST_MASS
            body.inertia = [GHOST_INERTIA] * 3
        for g in body.geoms:
            foot = body.name.endswith("_foot")
            g.contype = 0 if (foot and footpad) else ROBOT_GROUP
            g.conaffinity = 0
            g.friction = [mu, 0.005, 0.0001]
            g.solref = [timeconst, 1.0]
    world = spec.worldbody
    quat = _wxyz(matrix_to_quat(R_gw))
    boxes = ground_boxes(block, GROUND_HALF)
    half0, centre0 = boxes[0]
    top = np.asarray(centre0) + np.array([0.0, 0.0, half0[2]])  # the slab's top face
    world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE,
                   size=[GROUND_HALF[0], GROUND_HALF[1], 0.1], pos=(R_gw @ top).tolist(),
                   quat=quat.tolist(), contype=0, conaffinity=GROUND_GROUP,
                   friction=[mu, 0.005, 0.0001], solref=[timeconst, 1.0])
    for i, (half, centre) in enumerate(boxes[1:]):
        world.add_geom(name=f"ground_{i + 1}", type=mujoco.mjtGeom.mjGEOM_BOX,
                       size=list(half), pos=(R_gw @ np.asarray(centre)).tolist(),
                       quat=quat.tolist(), contype=0, conaffinity=GROUND_GROUP,
                       friction=[mu, 0.005, 0.0001], solref=[timeconst, 1.0])
    model = spec.compile()
    for name in ("dof_damping", "dof_frictionloss", "dof_armature"):  # the URDF's zeros
        if np.any(getattr(model, name) != 0.0):
            raise ValueError(f"MuJoCo model: {name} is not zero")
    return model


@kernel
def _sense_kernel(qpos, qvel, xpos, xmat, xipos, cvel, subtree_com, feet, root, corners,
                  out, p, v, c):  # pragma: no cover - compiled
    """The sensors of the state ``mj_step1`` saw, from MuJoCo's arrays, into ``out`` (49,):
    [q (18), q̇ (18), base position (3), quaternion x y z w (4), linear velocity (3), angular
    velocity, world (3)], and the sole corners' positions p and velocities v (2, 4, 3), world,
    with the feet's centres of mass c (2, 3). Joints: qpos[7:25], qvel[6:24] (URDF order,
    checked at construction); base: the free joint (ω in the pelvis frame, rotated to world
    by R = xmat[root]); corners: p = o + R_f r, v = v₀ + ω × (p − c₀), where cvel is the
    spatial velocity [ω; v₀] at the subtree COM c₀ of ``root``, world axes."""
    for i in range(18):
        out[i] = qpos[7 + i]
        out[18 + i] = qvel[6 + i]
    out[36], out[37], out[38] = qpos[0], qpos[1], qpos[2]
    out[39], out[40], out[41], out[42] = qpos[4], qpos[5], qpos[6], qpos[3]
    out[43], out[44], out[45] = qvel[0], qvel[1], qvel[2]
    wl0, wl1, wl2 = qvel[3], qvel[4], qvel[5]
    for k in range(3):
        out[46 + k] = (xmat[root, 3 * k] * wl0 + xmat[root, 3 * k + 1] * wl1
                       + xmat[root, 3 * k + 2] * wl2)
    cx, cy, cz = subtree_com[root, 0], subtree_com[root, 1], subtree_com[root, 2]
    for s in range(2):
        b = feet[s]
        wx, wy, wz = cvel[b, 0], cvel[b, 1], cvel[b, 2]
        vx, vy, vz = cvel[b, 3], cvel[b, 4], cvel[b, 5]
        for k in range(3):
            c[s, k] = xipos[b, k]
        for n in range(4):
            rx, ry, rz = corners[n, 0], corners[n, 1], corners[n, 2]
            for k in range(3):
                p[s, n, k] = (xpos[b, k] + xmat[b, 3 * k] * rx + xmat[b, 3 * k + 1] * ry
                              + xmat[b, 3 * k + 2] * rz)
            dx, dy, dz = p[s, n, 0] - cx, p[s, n, 1] - cy, p[s, n, 2] - cz
            v[s, n, 0] = vx + wy * dz - wz * dy
            v[s, n, 1] = vy + wz * dx - wx * dz
            v[s, n, 2] = vz + wx * dy - wy * dx


@kernel
def _pad_wrench_kernel(f, fn, p, c, feet, xfrc):  # pragma: no cover - compiled
    """xfrc[feet[s]] = [Σ f; Σ (p − c) × f] over the corners where the pad pushes (fn > 0):
    the corner forces f (2, 4, 3) at p (2, 4, 3) as one wrench about each foot's COM c."""
    for s in range(2):
        b = feet[s]
        for k in range(6):
            xfrc[b, k] = 0.0
        for n in range(4):
            if fn[s, n] > 0.0:
                fx, fy, fz = f[s, n, 0], f[s, n, 1], f[s, n, 2]
                rx, ry, rz = p[s, n, 0] - c[s, 0], p[s, n, 1] - c[s, 1], p[s, n, 2] - c[s, 2]
                xfrc[b, 0] += fx
                xfrc[b, 1] += fy
                xfrc[b, 2] += fz
                xfrc[b, 3] += ry * fz - rz * fy
                xfrc[b, 4] += rz * fx - rx * fz
                xfrc[b, 5] += rx * fy - ry * fx


class MujocoBiped(PadBiped):
    """The MuJoCo biped on (possibly inclined) ground, with its sole sensors; the arguments are
    those of :class:`bipedrl.sim.biped.Biped` (``gui`` is not supported) and ``timeconst``,
    the contacts' solref time constant, s (``sim.mujoco_timeconst``)."""

    def __init__(self, params: RobotParams, contact: ContactConfig, terrain: TerrainConfig,
                 dt: float, urdf_dir: str, payload_kg: float = 0.0, seed: int = 0,
                 gui: bool = False, block: Block | None = None, timeconst: float = 0.02):
        if gui:
            raise ValueError("sim=mujoco has no GUI here (run the MCAP log in Foxglove)")
        self.params = params
        self.contact = contact
        self.dt = dt
        self.rng = np.random.default_rng(seed)
        self.R_gw = ground_rotation(terrain.slope_x_deg, terrain.slope_y_deg)
        self.normal = tuple(self.R_gw[:, 2].tolist())
        self.block = block if block is not None and block.height != 0.0 else None
        if payload_kg:  # in the plant's URDF, unknown to the controller's model
            ut = params.links["upper_trunk"]
            params = replace(params, links={**params.links, "upper_trunk": replace(
                ut, mass=ut.mass + payload_kg)})
            self.params = params
        self.urdf_path = write_urdf(params, f"{urdf_dir}/plant.urdf")
        footpad = contact.kind == "footpad"
        self.m = build_model(self.urdf_path.read_text(), dt, self.R_gw, contact.mu, footpad,
                             self.block, timeconst)
        self.d = mujoco.MjData(self.m)
        m = self.m
        self.link_names = urdf_link_names(params)
        self._body = {n: m.body(n).id for n in self.link_names}
        self._link_bodies = np.array([self._body[n] for n in self.link_names])
        jid = [m.joint(n).id for n in URDF_JOINTS]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jid])
        if not ((self._qadr == np.arange(7, 25)).all() and (self._vadr == np.arange(6, 24)).all()):
            raise ValueError("MuJoCo model: the joints are not in URDF_JOINTS order after the "
                             "free joint")  # the sense kernel reads qpos[7:25], qvel[6:24]
        self.pelvis = self._body["pelvis"]
        self.feet = np.array([self._body[f"{s}_foot"] for s in FEET])
        self.mass = float(m.body_mass.sum())
        self._mass_fraction = m.body_mass / self.mass  # (nbody,) world (0) first
        geom_body = m.geom_bodyid
        robot = geom_body != 0
        self._foot_geom = np.isin(geom_body, self.feet)
        self._other_geom = robot & ~self._foot_geom  # knees, trunk, arms ...
        self.corners_foot = params.sole_sensor_positions() + foot_sole_offset(params)  # (4, 3)
        self.pad = Pad(contact, dt, self.R_gw, self.block) if footpad else None
        self._tau = np.zeros(len(URDF_JOINTS))
        self._corner_f = np.zeros((2, 4, 3))
        self._normal_f = np.zeros((2, 4))
        self._p = np.empty((2, 4, 3))
        self._v = np.empty((2, 4, 3))
        self._c = np.empty((2, 3))
        self._push = np.zeros((m.nbody, 6))
        self._pushed = False
        self._fresh = False  # mj_step1 ran on the current state
        self._diverged = False  # MuJoCo reset its data after a non-finite state
        d = self.d  # MuJoCo's arrays are views into one buffer, fixed for the data's life
        self._arrays = (d.qpos, d.qvel, d.xpos, d.xmat, d.xipos, d.cvel, d.subtree_com)
        self._qfrc, self._xfrc = d.qfrc_applied, d.xfrc_applied
        self._out = np.empty(49)
        self._warnings = d.warning.number  # (mjNWARNING,) counters, a view
        W = mujoco.mjtWarning
        self._bad = (int(W.mjWARN_BADQPOS), int(W.mjWARN_BADQVEL), int(W.mjWARN_BADQACC))
        self.t = 0.0
        self._k = 0

    # ------------------------------------------------------------------ state
    def _sync(self) -> None:
        """``mj_step1`` on the current state, once: kinematics, COM velocities, collisions."""
        if not self._fresh:
            mujoco.mj_step1(self.m, self.d)
            self._fresh = True

    def _read_links(self) -> None:
        """The sensors of the current state (``mj_step1``): the body state into a fresh
        ``_out`` (49,), the corners into ``_p``, ``_v`` (:func:`_sense_kernel`)."""
        self._sync()
        self._out = np.empty(49)
        _sense_kernel(*self._arrays, self.feet, self.pelvis, self.corners_foot, self._out,
                      self._p, self._v, self._c)

    def _set_state(self, pos: np.ndarray, quat_xyzw: np.ndarray, q: np.ndarray,
                   lin: np.ndarray, ang_world: np.ndarray, dq: np.ndarray) -> None:
        d = self.d
        d.qpos[0:3] = pos
        d.qpos[3:7] = _wxyz(np.asarray(quat_xyzw, float))
        d.qpos[self._qadr] = q
        R = quat_to_matrix(np.asarray(quat_xyzw, float))
        d.qvel[0:3] = lin
        d.qvel[3:6] = R.T @ np.asarray(ang_world, float)  # free joint: ω in the pelvis frame
        d.qvel[self._vadr] = dq
        self._fresh = False

    # ------------------------------------------------------------------ set-up
    def reset(self, init: InitialState, pivot: np.ndarray | None = None,
              sink: float = 0.0, tilt: tuple[float, float] = (0.0, 0.0)) -> None:
        """As :meth:`bipedrl.sim.biped.Biped.reset` (the same placement on the plane)."""
        R, place = self.placement(pivot, sink, tilt)
        pos = place(init.base_pos)
        rot = R @ quat_to_matrix(init.base_quat)
        mujoco.mj_resetData(self.m, self.d)
        self._set_state(pos, matrix_to_quat(rot), init.q, R @ init.base_lin_vel,
                        R @ init.base_ang_vel, init.dq)
        self.t = 0.0
        self._k = 0
        self._corner_f = np.zeros((2, 4, 3))
        self._normal_f = np.zeros((2, 4))
        self._pending = False
        self._push[:] = 0.0
        self._pushed = False
        self._diverged = False
        if self.pad is not None:
            if self.block is not None:
                self._read_links()
                self.pad.reset(self.corner_kinematics()[0])
            else:
                self.pad.reset()

    def sole_pose_in_base(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Sole-origin pose (p, R) of each foot in the pelvis frame at joint angles ``q``
        (poses the robot there, as :meth:`bipedrl.sim.biped.Biped.sole_pose_in_base`)."""
        self._set_state(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), q, np.zeros(3),
                        np.zeros(3), np.zeros(len(q)))
        self._sync()
        off = foot_sole_offset(self.params)
        out = []
        for f in self.feet:
            Rf = self.d.xmat[f].reshape(3, 3).copy()
            out.append((self.d.xpos[f] + Rf @ off, Rf))
        return out

    # ------------------------------------------------------------------ loop
    def sense(self) -> State:
        """The sensors, as :meth:`bipedrl.sim.biped.Biped.sense`: on the footpad the sole
        forces are those the pads exert at THIS state, also applied during the next step."""
        self._read_links()
        o = self._out  # fresh each call: the State's arrays are views into it
        if self._diverged:
            o[:] = np.nan
            self._p[:] = np.nan
        points, vel = self._p.copy(), self._v
        normal = self._sole_sensors(points, vel)
        return State(t=self.t, q=o[0:18], dq=o[18:36], base_pos=o[36:39], base_quat=o[39:43],
                     base_lin_vel=o[43:46], base_ang_vel=o[46:49], sole_forces=normal,
                     corner_points=points, corner_forces=self._corner_f)

    def corner_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions and velocities (2, 4, 3) of the sole corners at the last
        :meth:`_read_links` (new arrays)."""
        return self._p.copy(), self._v.copy()

    def send(self) -> None:
        """This step's inputs: the joint torques of :meth:`apply` into ``qfrc_applied`` and,
        on the footpad, the pad forces of the last :meth:`sense` (evaluated now if it was not
        called) into ``xfrc_applied``, plus any push."""
        self._sync()
        self._qfrc[6:24] = self._tau
        xfrc = self._xfrc
        if self.pad is not None:
            if not self._pending:
                self._read_links()
                p, v = self.corner_kinematics()
                self._corner_f, self._normal_f = self.pad.forces(p, v)
                self._points = p
            _pad_wrench_kernel(self._corner_f, self._normal_f, self._points, self._c,
                               self.feet, xfrc)
            self._pending = False
        if self._pushed:
            xfrc += self._push

    def advance(self) -> None:
        """``mj_step2``: the dynamics and one Euler step of dt with the inputs of
        :meth:`send`; then the rigid contact forces of that step are read.

        MuJoCo answers a non-finite or huge state or acceleration by resetting the data to
        the model's rest pose and going on; that is seen here by its warning counters, and the
        plant then senses NaN from then on (the loop's ``diverged``, as a PyBullet state
        turning NaN)."""
        mujoco.mj_step2(self.m, self.d)
        self._fresh = False
        w = self._warnings
        if w[self._bad[0]] or w[self._bad[1]] or w[self._bad[2]]:
            self._diverged = True
        if self._pushed:
            self._xfrc[:] = 0.0
            self._push[:] = 0.0
            self._pushed = False
        if self.pad is None:
            self._read_rigid_contacts()
        self._k += 1
        self.t = self._k * self.dt

    def bare_step_us(self, tau: np.ndarray, n: int) -> float:
        """µs per ``mj_step`` with constant joint torques ``tau``, nothing else (the bench's
        reference, as :meth:`bipedrl.sim.biped.Biped.bare_step_us`)."""
        m, d = self.m, self.d
        d.qfrc_applied[self._vadr] = np.asarray(tau, float)
        d.xfrc_applied[:] = 0.0
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        self._fresh = False
        return (time.perf_counter() - t0) / max(n, 1) * 1e6

    def _read_rigid_contacts(self) -> None:
        """Sole sensors on ``contact=rigid``: each sole contact's force of the last step (from
        MuJoCo's constraint solver) on the nearest corner."""
        f = np.zeros((2, 4, 3))
        fn = np.zeros((2, 4))
        d, m = self.d, self.m
        n = self.R_gw[:, 2]
        ncon = d.ncon
        if ncon:
            geom = d.contact.geom[:ncon]  # (ncon, 2)
            six = np.zeros(6)
            pts = None
            for i in range(ncon):
                g1, g2 = int(geom[i, 0]), int(geom[i, 1])
                g = g1 if self._foot_geom[g1] else g2 if self._foot_geom[g2] else -1
                if g < 0:
                    continue
                if pts is None:
                    # corners of the state the contacts were found at (the step's start)
                    pts = self._points_at_contact()
                mujoco.mj_contactForce(m, d, i, six)
                frame = d.contact.frame[i].reshape(3, 3)  # rows: normal (geom1 -> geom2), t1, t2
                force = frame.T @ six[:3]  # the force geom1 exerts on geom2, world
                if g == g1:
                    force = -force
                s = int(np.nonzero(self.feet == m.geom_bodyid[g])[0][0])
                dd = pts[s] - d.contact.pos[i]
                k = int(np.argmin(np.einsum("ij,ij->i", dd, dd)))
                f[s, k] += force
                fn[s, k] += float(force @ n)
        self._corner_f, self._normal_f = f, fn

    def _points_at_contact(self) -> np.ndarray:
        """The corner positions of the step's start (kept by the last :meth:`_read_links`)."""
        return self._p

    def push(self, link: str, force: np.ndarray, point_local: np.ndarray) -> None:
        """Apply ``force`` (world, N) at ``point_local`` (link frame, m) for the next step."""
        self._sync()
        b = self._body[link]
        d = self.d
        world = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.asarray(point_local, float)
        F = np.asarray(force, float)
        self._push[b, 0:3] += F
        self._push[b, 3:6] += np.cross(world - d.xipos[b], F)
        self._pushed = True

    # ------------------------------------------------------------------ queries
    def link_frames(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Names, positions (L, 3) and quaternions (L, 4, x y z w) of every link frame."""
        self._sync()
        b = self._link_bodies
        wxyz = self.d.xquat[b]
        return self.link_names, self.d.xpos[b].copy(), wxyz[:, [1, 2, 3, 0]].copy()

    def com(self) -> np.ndarray:
        """Whole-body centre of mass, world, m."""
        self._sync()
        return self._mass_fraction @ self.d.xipos

    def non_foot_contact(self) -> bool:
        """True when any body other than the feet touches the ground (MuJoCo's contacts of
        the last collision pass)."""
        ncon = self.d.ncon
        if not ncon:
            return False
        g = self.d.contact.geom[:ncon]
        return bool(self._other_geom[g].any())

    def close(self) -> None:
        """Nothing to release (MuJoCo's model and data are freed with the object)."""
