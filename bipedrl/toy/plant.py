"""The toy balance plant, re-exported from :mod:`bipedrl.sim.toy_plant` (the simulator side lives
in ``bipedrl/sim``, the only package that imports PyBullet)."""

from bipedrl.sim.toy_plant import (
    ToyPlant,
    ToySense,
    equilibrium_posture,
    nominal_forces,
    posture_pd,
    toy_urdf,
    upright_posture,
)

__all__ = ["ToyPlant", "ToySense", "equilibrium_posture", "nominal_forces", "posture_pd",
           "toy_urdf",
           "upright_posture"]
