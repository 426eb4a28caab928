"""Table 1 of the paper: link lengths, masses and inertia tensors of the biped.

Everything is SI: lengths in m, masses in kg, inertias in kg·m² about the link's
centre of mass, in the link frame (z along the link for the leg, trunk and arm
links; x along the foot).

Two deliberate departures from the printed table, both minimal and tested:

* The printed masses sum to 78.66 kg while the text says "m = 70 kg". We follow
  the table; :func:`total_mass` states the total.
* Two printed tensors are not physical: they break the triangle inequality
  I_a + I_b >= I_c that every rigid body satisfies (PyBullet silently zeroes such a
  tensor). We change one principal moment of each, the smallest change that makes
  the tensor physical, keeping a margin of 1e-4 kg·m² so that round-off cannot
  undo it:
    - ankle:   I_x 0.0006 -> 0.0011   (I_y = 0.0055 > I_x + I_z = 0.0051 as printed)
    - forearm: I_y 0.0425 -> 0.0260   (I_y = 0.0425 > I_x + I_z = 0.0264 as printed)
* The hand has zero mass and inertia in the table; it is not modelled as a body.

Geometry the table does not give (our choices, all configurable): the hip joint
spacing, the foot sole and sensor layout (l1, l2, l3 of Fig. 3a) and the
shoulder placement.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class Link:
    """One row of Table 1."""

    name: str
    length: float  # m
    mass: float  # kg
    inertia: tuple[float, float, float]  # (I_x, I_y, I_z) kg·m² about the COM

    def is_physical(self, tol: float = 0.0) -> bool:
        """True when the principal moments satisfy the triangle inequalities."""
        ix, iy, iz = self.inertia
        return (
            min(ix, iy, iz) >= 0.0
            and ix + iy >= iz - tol
            and iy + iz >= ix - tol
            and ix + iz >= iy - tol
        )


#: Table 1 exactly as printed (for tests and the README).
TABLE1_PRINTED: dict[str, Link] = {
    link.name: link
    for link in (
        Link("foot", 0.250, 1.15, (0.0060, 0.0054, 0.0014)),
        Link("ankle", 0.100, 1.53, (0.0006, 0.0055, 0.0045)),
        Link("shin", 0.420, 3.21, (0.0393, 0.0393, 0.0038)),
        Link("thigh", 0.440, 8.41, (0.1120, 0.1200, 0.0300)),
        Link("lower_trunk", 0.270, 6.96, (0.0700, 0.0565, 0.0627)),
        Link("upper_trunk", 0.400, 30.85, (1.5140, 1.3700, 0.2830)),
        Link("head", 0.220, 5.83, (0.0397, 0.0428, 0.0295)),
        Link("upper_arm", 0.308, 2.07, (0.0200, 0.0200, 0.0022)),
        Link("forearm", 0.264, 1.14, (0.0250, 0.0425, 0.0014)),
        Link("hand", 0.120, 0.0, (0.0, 0.0, 0.0)),
    )
}

#: Minimal corrections of the two non-physical tensors (see module docstring).
INERTIA_FIXES: dict[str, tuple[float, float, float]] = {
    "ankle": (0.0011, 0.0055, 0.0045),
    "forearm": (0.0250, 0.0260, 0.0014),
}

#: How many of each link the robot has (the hand is not a body).
LINK_COUNT: dict[str, int] = {
    "foot": 2,
    "ankle": 2,
    "shin": 2,
    "thigh": 2,
    "lower_trunk": 1,
    "upper_trunk": 1,
    "head": 1,
    "upper_arm": 2,
    "forearm": 2,
    "hand": 0,
}


def table1() -> dict[str, Link]:
    """Table 1 with the two inertia fixes applied."""
    return {
        name: replace(link, inertia=INERTIA_FIXES.get(name, link.inertia))
        for name, link in TABLE1_PRINTED.items()
    }


@dataclass(frozen=True)
class Geometry:
    """Dimensions the table does not give. All in m."""

    ankle_height: float = 0.06
    """Height of the ankle-roll axis above the sole (foot thickness), m."""
    l1: float = 0.08
    """Sole: distance from the ankle axis back to the heel sensors 1, 2 (Fig. 3a), m."""
    l2: float = 0.17
    """Sole: distance from the ankle axis forward to the toe sensors 3, 4 (Fig. 3a), m.
    l1 + l2 = 0.25 m, the foot length of Table 1."""
    l3: float = 0.12
    """Sole: lateral distance between the left and right sensor rows (Fig. 3a), m."""
    hip_width: float = 0.20
    """Lateral distance between the two hip joints, m."""
    shoulder_width: float = 0.40
    """Lateral distance between the two shoulder joints, m."""
    shoulder_drop: float = 0.04
    """Shoulder joints sit this far below the top of the upper trunk, m."""


@dataclass(frozen=True)
class RobotParams:
    """The robot as built: Table 1 links, geometry, and per-link scale factors.

    ``mass_scale`` / ``inertia_scale`` map a link name of Table 1 to a factor; the
    controller's model uses them to study model error (the plant keeps 1.0).
    """

    links: dict[str, Link] = field(default_factory=table1)
    geometry: Geometry = field(default_factory=Geometry)

    def scaled(self, mass_scale: float = 1.0, inertia_scale: float = 1.0,
               per_link: dict[str, float] | None = None,
               per_link_inertia: dict[str, float] | None = None) -> RobotParams:
        """A copy with every mass and inertia scaled, and per link by ``per_link`` (mass and,
        unless ``per_link_inertia`` names the link, inertia)."""
        per_link = per_link or {}
        per_link_inertia = per_link_inertia or {}
        links = {}
        for name, link in self.links.items():
            s = per_link.get(name, 1.0)
            si = per_link_inertia.get(name, s)
            links[name] = replace(
                link,
                mass=link.mass * mass_scale * s,
                inertia=tuple(i * inertia_scale * si for i in link.inertia),  # type: ignore[arg-type]
            )
        return replace(self, links=links)

    def total_mass(self) -> float:
        """Sum of all body masses, kg (78.66 kg for Table 1)."""
        return float(sum(self.links[n].mass * c for n, c in LINK_COUNT.items()))

    def sole_sensor_positions(self) -> np.ndarray:
        """(4, 3) positions of sensors F1..F4 in the foot frame, m.

        Frame: origin on the sole below the ankle axis, x forward, y left, z up.
        Fig. 3a numbering: 1, 2 at the heel (x = -l1), 3, 4 at the toe (x = +l2);
        1, 3 on the right edge (y = -l3/2), 2, 4 on the left edge (y = +l3/2).
        """
        g = self.geometry
        h = g.l3 / 2
        return np.array(
            [[-g.l1, -h, 0.0], [-g.l1, h, 0.0], [g.l2, -h, 0.0], [g.l2, h, 0.0]]
        )
