"""What the two biped plants share, engine aside: the pads' equilibrium at t = 0, torques held
for the next step, and the fall check's named queries on the ground plane.

:class:`PadBiped` is the base of :class:`bipedrl.sim.biped.Biped` (PyBullet) and
:class:`bipedrl.sim.mujoco_plant.MujocoBiped` (MuJoCo). A subclass provides ``reset``,
``_read_links`` (the feet's kinematics of the current state), ``corner_kinematics``, ``com``,
``send`` / ``advance`` and the attributes ``pad``, ``R_gw``, ``normal``, ``mass``, ``dt``.
No engine is imported here.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bipedrl.robot.frames import up_axis
from bipedrl.state import InitialState


class PadBiped:
    """The engine-independent half of a biped plant (see the module docstring)."""

    pad: Any
    """The elastic pads (:class:`bipedrl.sim.footpad.Pad`), ``None`` on rigid contact."""
    block: Any
    """The height step (:class:`bipedrl.sim.ground.Block`) or ``None``."""
    R_gw: np.ndarray
    """(3, 3) ground -> world rotation."""
    normal: tuple[float, float, float]
    """The ground normal n = R_gw[:, 2], world (floats: the fall check reads it every step)."""
    mass: float
    dt: float
    contact: Any
    """The contact settings (:class:`bipedrl.sim.footpad.ContactConfig`: sensor noise, bias)."""
    rng: np.random.Generator
    _tau: np.ndarray
    _corner_f: np.ndarray
    _normal_f: np.ndarray
    _pending: bool
    _points: np.ndarray

    # -------------------------------------------------------- what an engine provides
    def reset(self, init: InitialState, pivot: np.ndarray | None = None, sink: float = 0.0,
              tilt: tuple[float, float] = (0.0, 0.0)) -> None:
        raise NotImplementedError

    def _read_links(self) -> None:
        raise NotImplementedError

    def corner_kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def com(self) -> np.ndarray:
        raise NotImplementedError

    def send(self) -> None:
        raise NotImplementedError

    def advance(self) -> None:
        raise NotImplementedError

    # -------------------------------------------------------- shared

    def placement(self, pivot: np.ndarray | None = None, sink: float = 0.0,
                  tilt: tuple[float, float] = (0.0, 0.0)):
        """How :meth:`reset` places a flat-ground pose on the inclined plane: the rotation R
        (R_gw, then ``tilt`` rad about the ground's x and y axes) and the map of a flat-ground
        point p (world) to pivot + R (p − pivot) − (sink + n·pivot) R e_z, i.e. rotated about
        ``pivot`` (default the origin) and moved with it onto the plane through the origin
        (without the last term a pivot off the x axis, the left sole at y = +0.1 m, put every
        sole point n·pivot off the plane: 3.5 mm at γ2 = 2°), pushed ``sink`` m into it."""
        pivot = np.zeros(3) if pivot is None else np.asarray(pivot, float)
        tx, ty = tilt
        rx = np.array([[1, 0, 0], [0, np.cos(tx), -np.sin(tx)], [0, np.sin(tx), np.cos(tx)]])
        ry = np.array([[np.cos(ty), 0, np.sin(ty)], [0, 1, 0], [-np.sin(ty), 0, np.cos(ty)]])
        R = self.R_gw @ rx @ ry
        shift = (sink + float(self.R_gw[:, 2] @ pivot)) * R[:, 2]

        def place(p: np.ndarray) -> np.ndarray:
            return pivot + R @ (p - pivot) - shift

        return R, place

    def preload(self, init: InitialState, pivot: np.ndarray, target: np.ndarray | None,
                iterations: int = 6) -> tuple[float, tuple[float, float]]:
        """(sink, tilt) that put the pads in equilibrium at t = 0, so a run starts without the
        transient of a sole dropped flat onto its pad.

        ``target`` (2, 4): the sensor forces wanted at t = 0 (the gait's nominal F_i⁰, which
        include the dynamic reactions); ``None``: static equilibrium, the total normal force
        m·g·cos and the centre of pressure under the centre of mass (the ZMP of a robot at
        rest). Three unknowns (sink along the normal, tilt about the ground x and y axes) are
        solved by Newton's method on the pad's spring law (no damping: the robot is at rest
        relative to the pad). Returns the values to pass to :meth:`reset`.
        """
        from bipedrl.sim.footpad import PadState, pad_forces

        if self.pad is None:
            return 0.0, (0.0, 0.0)
        n = self.R_gw[:, 2]
        Rg = self.R_gw

        def residual(x: np.ndarray) -> np.ndarray:
            self.reset(init, pivot=pivot, sink=float(x[0]), tilt=(float(x[1]), float(x[2])))
            self._read_links()
            pts, _ = self.corner_kinematics()
            _, fn = pad_forces(pts, np.zeros_like(pts), Rg, self.pad.params, PadState(),  # type: ignore[union-attr]
                               self.dt, self.pad.level)  # type: ignore[union-attr]
            xy = (pts.reshape(-1, 3) @ Rg)[:, :2]  # ground-frame corner positions
            F = fn.reshape(-1)
            if target is None:
                com = self.com()
                below = com - (float(n @ com) / float(n[2])) * np.array([0.0, 0.0, 1.0])
                c = (below @ Rg)[:2]  # the static CoP: the ground point vertically below the COM
                want = np.array([self.mass * 9.81 * float(n[2]), 0.0, 0.0])
            else:
                c = (pivot @ Rg)[:2]
                Ft = np.asarray(target, float).reshape(-1)
                want = np.array([Ft.sum(), Ft @ (xy[:, 1] - c[1]), Ft @ (xy[:, 0] - c[0])])
            return np.array([F.sum(), F @ (xy[:, 1] - c[1]), F @ (xy[:, 0] - c[0])]) - want

        x = np.array([self.pad.static_deflection(self.mass * 9.81, 8), 0.0, 0.0])
        if self.block is not None:  # feet over the block start on its level (a pit: its floor)
            self.reset(init, pivot=pivot, sink=float(x[0]))
            x[0] -= float(self.pad.level.mean())
        steps = np.array([1e-5, 1e-5, 1e-5])
        for _ in range(iterations):
            r = residual(x)
            J = np.column_stack([(residual(x + np.eye(3)[i] * steps[i]) - r) / steps[i]
                                 for i in range(3)])
            dx = np.linalg.lstsq(J, -r, rcond=None)[0]
            x = x + dx
            if np.abs(dx).max() < 1e-9:
                break
        return float(x[0]), (float(x[1]), float(x[2]))

    def _sole_sensors(self, points: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """The sole sensors F1..F4 (2, 4), N, of corners at ``points`` moving at ``vel``
        (2, 4, 3): on the footpad the pads' forces at THIS state are computed and held for
        the next step's :meth:`send`; the sensors read them with the configured noise and
        bias (the pads do not)."""
        if self.pad is not None:
            self._corner_f, self._normal_f = self.pad.forces(points, vel)
            self._pending = True
            self._points = points
        normal = self._normal_f
        cc = self.contact
        if cc.sensor_noise > 0 or cc.sensor_bias:  # the sensors read wrong, the pads do not
            noise = self.rng.normal(0, cc.sensor_noise, normal.shape) if cc.sensor_noise > 0 \
                else 0.0
            normal = np.maximum(0.0, normal + noise + cc.sensor_bias)
        return normal

    def apply(self, tau: np.ndarray) -> None:
        """Joint torques (18,) in URDF order, N·m, held for the next step."""
        self._tau = np.asarray(tau, float)

    def step(self) -> None:
        """Advance one control period dt: :meth:`send` the inputs, then :meth:`advance`."""
        self.send()
        self.advance()

    def ground_height(self, point: np.ndarray) -> float:
        """Signed height of a world point above the ground plane, m (in floats: the fall check
        calls it every step)."""
        (px, py, pz), (nx, ny, nz) = point.tolist(), self.normal
        return px * nx + py * ny + pz * nz

    def pelvis_up(self, base_quat: np.ndarray) -> float:
        """cos of the angle between the pelvis z axis (orientation ``base_quat``, x, y, z, w)
        and the ground normal, in Python floats (the fall check runs every step)."""
        ux, uy, uz = up_axis(base_quat)
        nx, ny, nz = self.normal
        return ux * nx + uy * ny + uz * nz
