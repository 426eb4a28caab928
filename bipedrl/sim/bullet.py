"""PyBullet plumbing the plants share: a world with the inclined ground, and the pad's corner
forces handed to PyBullet. (``pb`` is the pybullet module, imported lazily by the plants.)"""

from __future__ import annotations

import numpy as np

from bipedrl.robot.frames import matrix_to_quat
from bipedrl.sim.base import GROUND_HALF
from bipedrl.sim.ground import Block, ground_boxes

GRAVITY = 9.81  # m/s²


def new_world(pb, dt: float, R_gw: np.ndarray, gui: bool = False,
              ground_rgba: list[float] | None = None, mu: float | None = None,
              block: Block | None = None) -> tuple[int, list[int]]:
    """(client id, ground bodies) of a fresh world: gravity −9.81 m/s² along world z, fixed
    step ``dt`` without sub-steps, and a large box whose top face is the ground plane through
    the origin, rotated by ``R_gw`` (ground → world). ``ground_rgba``: a visual shape; ``mu``:
    the ground's friction coefficient (no restitution). ``block``: a height step under a
    footstep; the ground is then the boxes of :func:`~bipedrl.sim.ground.ground_boxes`, so
    that the robot's other links (a knee in a fall) and rigid contact meet the same step as
    the pads. Each box is a body of its own: a compound shape changed PyBullet's rigid contact
    on the plane itself (measured: the rigid half-step fell with a block 10 m away)."""
    c = pb.connect(pb.GUI if gui else pb.DIRECT)
    pb.resetSimulation(physicsClientId=c)
    pb.setGravity(0, 0, -GRAVITY, physicsClientId=c)
    pb.setPhysicsEngineParameter(fixedTimeStep=dt, numSubSteps=0, physicsClientId=c)
    pb.setTimeStep(dt, physicsClientId=c)
    bodies = []
    for half, centre in ground_boxes(block, GROUND_HALF):
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=c)
        vis = -1
        if ground_rgba is not None:
            vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=half, rgbaColor=ground_rgba,
                                       physicsClientId=c)
        at = R_gw @ np.asarray(centre)  # the plane's box: its top face through 0
        ground = pb.createMultiBody(0, shape, vis, at.tolist(), matrix_to_quat(R_gw).tolist(),
                                    physicsClientId=c)
        if mu is not None:
            pb.changeDynamics(ground, -1, lateralFriction=mu, restitution=0.0, physicsClientId=c)
        bodies.append(ground)
    return c, bodies


def apply_corner_forces(pb, cid: int, body: int, links: list[int], f: np.ndarray,
                        p: np.ndarray, on: np.ndarray) -> None:
    """Apply the corner forces ``f`` (feet, 4, 3) at the corners ``p`` (feet, 4, 3), world
    frame, to the ``links`` of ``body`` (one per foot), where ``on`` (feet, 4) is positive: a
    mask, or the pads' normal forces (a corner where its pad pushes; compared in Python
    floats, not by a numpy comparison, ≈ 0.5 µs a step)."""
    frame = pb.WORLD_FRAME  # (the client id passed by position: 0.25 µs a call less)
    for link, F, P, ON in zip(links, f.tolist(), p.tolist(), on.tolist(), strict=True):
        for Fk, Pk, ONk in zip(F, P, ON, strict=True):
            if ONk > 0.0:
                pb.applyExternalForce(body, link, Fk, Pk, frame, cid)
