"""The reduced balance plant of issue 6 (a foot on the pad carrying an inverted pendulum) and
its episode runner, where the compensators of Sect. 4.2 are proven before the biped.

* :class:`~bipedrl.sim.toy_plant.ToyPlant` — ``reset()``, ``sense()``, ``apply(tau (2,))``,
  ``step()``, ``close()``;
* :func:`~bipedrl.toy.run.run_toy` — ``run_toy(cfg, out_dir) -> summary row``.
"""

from bipedrl.toy.plant import ToyPlant, ToySense, nominal_forces, posture_pd
from bipedrl.toy.run import LEARNING_COLUMNS, TRACE_COLUMNS, make_compensator, run_toy

__all__ = ["LEARNING_COLUMNS", "TRACE_COLUMNS", "ToyPlant", "ToySense", "make_compensator",
           "nominal_forces", "posture_pd", "run_toy"]
