"""A height step of the ground under one footstep (issue 13): the block, its boxes, and the
ground height each pad corner sees.

The ground is the plane of :mod:`bipedrl.sim.biped` (through the world origin, normal
n = R_gw[:, 2]) with one :class:`Block`: a rectangle of the ground frame (x along the walking
direction, y to the left) whose top lies ``height`` above the plane along n (a pit for
``height`` < 0). Everything here is in the ground frame, m.

**Where the block is** (:func:`footstep_block`): under the landing footprint of footstep k,
in that foot's lane only (the sole's width plus :data:`MARGIN` each side: the other foot never
walks on it), and along x from the middle of the swing that brings the foot there to the
middle of the swing that takes it away (or :data:`MARGIN` past the toe when the foot does not
move again). The swing is highest there (s = 0.5 of single support), so a foot that follows
its nominal path crosses the edges above the block for |height| below the swing's height at
the crossing: 4.4 cm on a steady step of the default walk (0.8 m swing, 5 cm clearance), 3 cm
on the first and last (0.4 m). It is "just that footprint", widened along the swing, not a
terrace: the footsteps before and after it are on the plane.

**What a pad corner sees** (:func:`corner_levels`): the pad law of :mod:`bipedrl.sim.footpad`
assumes one plane; each corner unit gets its own plane instead, the ground plane offset along n
by a *level*: the block's height under the corner, or 0. A corner's level drops at once when
it leaves a raised block (or enters a pit): its support ends at the edge. It rises only when
the corner is above the new top, so no corner ever finds itself deep inside the pad (the pad
has no side faces: a corner that meets a block lower than its top passes through the side and
keeps the ground below until it is lifted above the top; a real step would stop the toe, here
the foot lands on the plane within the block's outline). On the plane and on the block alike
the sole sinks by the same pad deflection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MARGIN = 0.03
"""Clearance of the block around the sole's width (and past the toe of a last footprint), m."""


@dataclass(frozen=True)
class Block:
    """A block (``height`` > 0) or pit (< 0) on the ground plane; ground frame, m."""

    x0: float
    """Back edge (smaller x), m."""
    x1: float
    """Front edge, m."""
    y0: float
    """Right edge (smaller y), m."""
    y1: float
    """Left edge, m."""
    height: float
    """Top (pit: floor) above the ground plane along its normal, m."""

    def __post_init__(self) -> None:
        if not (self.x0 < self.x1 and self.y0 < self.y1):
            raise ValueError(f"Block: empty outline x [{self.x0}, {self.x1}] y [{self.y0}, "
                             f"{self.y1}] m")

    def height_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground height at ground-frame points (x, y), m: ``height`` inside, 0 outside."""
        inside = (x >= self.x0) & (x <= self.x1) & (y >= self.y0) & (y <= self.y1)
        return np.where(inside, self.height, 0.0)

    def shifted(self, dx: float, dy: float) -> Block:
        """The same block moved by (dx, dy), m."""
        return Block(self.x0 + dx, self.x1 + dx, self.y0 + dy, self.y1 + dy, self.height)

    def cube(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre (3,), size (3,)) of the solid between the plane and the top (pit: the
        hollow between its floor and the plane), ground frame, m (for drawing)."""
        h = self.height
        return (np.array([(self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2, h / 2]),
                np.array([self.x1 - self.x0, self.y1 - self.y0, abs(h)]))


def ground_boxes(block: Block | None, half: tuple[float, float, float]
                 ) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
    """The ground as boxes (half extents, centre), ground frame, m, for PyBullet: the slab of
    half extents ``half`` whose top face is the plane, and the block on it; a pit lowers the
    slab to the pit's floor and surrounds the pit with four slabs up to the plane."""
    X, Y, Z = half
    if block is None or block.height == 0.0:
        return [(half, (0.0, 0.0, -Z))]
    b, h = block, block.height
    if h > 0:
        return [(half, (0.0, 0.0, -Z)),
                (((b.x1 - b.x0) / 2, (b.y1 - b.y0) / 2, h / 2),
                 ((b.x0 + b.x1) / 2, (b.y0 + b.y1) / 2, h / 2))]
    d = -h / 2  # half the pit's depth: the rim slabs span [h, 0]
    xm = (b.x0 + b.x1) / 2
    return [(half, (0.0, 0.0, h - Z)),
            (((b.x0 + X) / 2, Y, d), ((b.x0 - X) / 2, 0.0, -d)),  # behind the pit
            (((X - b.x1) / 2, Y, d), ((b.x1 + X) / 2, 0.0, -d)),  # ahead of it
            (((b.x1 - b.x0) / 2, (b.y0 + Y) / 2, d), (xm, (b.y0 - Y) / 2, -d)),  # right
            (((b.x1 - b.x0) / 2, (Y - b.y1) / 2, d), (xm, (b.y1 + Y) / 2, -d))]  # left


def footstep_block(at: np.ndarray, lift_off: np.ndarray, next_landing: np.ndarray | None,
                   corners: np.ndarray, height: float) -> Block:
    """The block under a footprint (module docstring), flat-ground coordinates, m.

    at: (≥ 2,) sole origin where the foot lands; lift_off: where the swing that brings it there
    began; next_landing: where that foot lands next (None: it stays); corners (4, ≥ 2): the
    sole corners in the foot frame (flat feet, yaw 0). Raises ValueError when the footprint
    overlaps the one the foot comes from or goes to (a swing shorter than the sole): the block
    would be under the foot before or after that step too.
    """
    lo, hi = float(np.min(corners[:, 0])), float(np.max(corners[:, 0]))  # heel, toe
    c = (lo + hi) / 2  # the sole's centre, foot frame
    x = float(at[0])
    if float(lift_off[0]) + hi >= x + lo:
        raise ValueError(f"terrain.height_step: the swing to this footstep ({x - lift_off[0]:.3f}"
                         f" m) is shorter than the sole ({hi - lo:.3f} m)")
    x0 = min((float(lift_off[0]) + x) / 2 + c, x + lo - MARGIN)
    x0 = max(x0, float(lift_off[0]) + hi + 1e-3)
    if next_landing is None:
        x1 = x + hi + MARGIN
    else:
        xn = float(next_landing[0])
        if x + hi >= xn + lo:
            raise ValueError(f"terrain.height_step: the swing from this footstep ({xn - x:.3f}"
                             f" m) is shorter than the sole ({hi - lo:.3f} m)")
        x1 = min(max((x + xn) / 2 + c, x + hi + MARGIN), xn + lo - 1e-3)
    y = float(at[1])
    return Block(x0, x1, y + float(np.min(corners[:, 1])) - MARGIN,
                 y + float(np.max(corners[:, 1])) + MARGIN, float(height))


def corner_levels(block: Block, level: np.ndarray, p: np.ndarray, R_gw: np.ndarray
                  ) -> np.ndarray:
    """The ground level (2, 4) each pad corner sees now, m along the normal (module docstring).

    level: (2, 4) the levels of the last step; p: (2, 4, 3) world corner positions; R_gw: the
    ground rotation (ground → world). A level drops to the block's height under the corner at
    once; it rises only when the corner is at or above the new level.
    """
    g = p.reshape(-1, 3) @ R_gw  # (8, 3) ground frame: x, y and the height above the plane
    target = block.height_at(g[:, 0], g[:, 1])  # (8,)
    old = level.reshape(-1)
    return np.where((target <= old) | (g[:, 2] >= target), target, old).reshape(level.shape)
