"""The plant interface: what the experiment loop may ask of a simulated robot.

``bipedrl.sim`` is the only package that imports PyBullet (lazily, inside the plants'
constructors). A plant is the "real" robot: the loop reads it through :meth:`Plant.sense`
(the sensors), commands it through :meth:`Plant.apply` (joint torques held for the next
step) and :meth:`Plant.step`, and asks it the named physical questions a fall check needs.
Controllers never see a plant, only the :class:`~bipedrl.state.State` it senses.

Three plants implement it: :class:`bipedrl.sim.biped.Biped` (the 20-DOF robot of Table 1 in
PyBullet, a :class:`LeggedPlant`), :class:`bipedrl.sim.mujoco_plant.MujocoBiped` (the same
robot in MuJoCo, ``sim=mujoco``, the only importer of mujoco) and
:class:`bipedrl.sim.toy.ToyPlant` (one foot carrying an inverted pendulum); the tests add a
PyBullet-free mock (``tests/test_loop.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

GROUND_HALF = (50.0, 50.0, 0.5)  # m, half extents of the ground box


@dataclass
class HeightStep:
    """The ground under one footstep of the gait raised or lowered (issue 13): a block (or a
    pit) of ``height`` under the landing footprint of footstep ``step``, which the controller
    does not know of. Its extent is :func:`bipedrl.sim.ground.footstep_block`'s."""

    step: int = 1
    """Footstep of the gait, 1-based, numbered as the rows of ``steps.csv`` (walk: 1 ..
    ``gait.n_steps``; half-step: 1)."""
    height: float = 0.0
    """Height of the block's top above the ground plane along its normal, m (negative: a pit;
    0 = off), within ±0.1."""


START_POSES = ("perpendicular", "upright")
"""The start poses of a walk on an inclined ground (``terrain.start``)."""


@dataclass
class TerrainConfig:
    """The ground plane. The nominal gait is planned for flat ground; a slope is the unknown
    perturbation of the paper's Sect. 5, and so is a height step under one footstep."""

    slope_x_deg: float = 0.0
    """γ1, longitudinal inclination (positive: uphill in +x), degrees, within ±20."""
    slope_y_deg: float = 0.0
    """γ2, lateral inclination (positive: the ground rises towards +y), degrees, within ±20."""
    start: str = "perpendicular"
    """How a gait's walk starts on an inclined ground: ``perpendicular`` (the flat-ground start
    pose rotated with the ground, the body perpendicular to the slope, as the paper's slope
    experiments) or ``upright`` (the soles on the slope, the pelvis upright with its planned
    orientation and where q_ref's footholds put it, the legs solved for both: q_ref's own
    reference at t = 0). The same on flat ground."""
    height_step: HeightStep = field(default_factory=HeightStep)
    """A block or pit under one footstep, e.g. ``terrain.height_step.height=0.02`` (2 cm up
    under footstep ``terrain.height_step.step``)."""

    def validate(self) -> None:
        if self.start not in START_POSES:
            raise ValueError(f"TerrainConfig.start must be one of {', '.join(START_POSES)}, "
                             f"got {self.start!r}")
        for key in ("slope_x_deg", "slope_y_deg"):
            if not abs(getattr(self, key)) <= 20.0:
                raise ValueError(f"TerrainConfig.{key} must be within ±20 degrees, "
                                 f"got {getattr(self, key)}")


ENGINES = ("pybullet", "mujoco")
"""The physics engines a biped run can use (``sim=...``)."""


@dataclass
class SimConfig:
    """Which physics engine simulates the biped (issue 29). Both step the same robot (the
    generated URDF of Table 1) with the same elastic footpad law (:mod:`bipedrl.sim.footpad`,
    applied as external forces), the same ground, pushes and payloads, at the run's ``dt``."""

    engine: str = "pybullet"
    """``pybullet`` (:class:`bipedrl.sim.biped.Biped`, the default) or ``mujoco``
    (:class:`bipedrl.sim.mujoco_plant.MujocoBiped`, MuJoCo >= 4)."""
    mujoco_timeconst: float = 0.02
    """MuJoCo only: the time constant of its soft contacts (``solref[0]``, damping ratio 1),
    s, for the bodies hitting the ground in a fall and for ``contact=rigid``; MuJoCo's
    default 0.02, at least 2·dt. (The elastic pad does not use it.)"""

    def validate(self) -> None:
        if not 0.0 < self.mujoco_timeconst <= 1.0:
            raise ValueError(f"SimConfig.mujoco_timeconst must be within (0, 1] s, got "
                             f"{self.mujoco_timeconst}")
        if self.engine not in ENGINES:
            raise ValueError(f"SimConfig.engine must be one of {', '.join(ENGINES)}, "
                             f"got {self.engine!r}")


class Plant(Protocol):
    """A simulated robot on the ground (SI units, world frame: z up against gravity)."""

    dt: float
    """Control and physics period, s."""
    t: float
    """Simulated time since the last reset, s."""
    mass: float
    """Total mass of the simulated robot, kg."""

    def sense(self) -> Any:
        """The sensors at this instant (a :class:`~bipedrl.state.State` for the biped)."""

    def apply(self, tau: np.ndarray) -> None:
        """Joint torques, N·m, held during the next :meth:`step`."""

    def step(self) -> None:
        """Advance the simulation by one period ``dt``."""

    def close(self) -> None:
        """Release the simulator."""


class LeggedPlant(Plant, Protocol):
    """A plant with a trunk and feet: the named physical queries a fall check asks."""

    def ground_height(self, point: np.ndarray) -> float:
        """Signed height of a world point above the ground plane, m."""

    def pelvis_up(self, base_quat: np.ndarray) -> float:
        """cos of the angle between the trunk's up axis (pose ``base_quat``) and the ground
        normal: 1 upright, 0 lying."""

    def non_foot_contact(self) -> bool:
        """True when a body other than the feet touches the ground."""
