"""P2, the compensator of dynamic reactions at the ZMP (Sect. 4.2).

* :class:`GaricCompensator` — the modified GARIC actor–critic learner (AEN, ASN = ANFIS, SAM);
* :class:`PICompensator` — the conventional PI of ΔM (the paper's ref. [27]), a baseline;
* :func:`distribute` — eq. 9 / eq. 10, from P_dr (2,) to joint torques (18,) in URDF order.

Both compensators share ``step(dM, e, R, learn) -> P_dr (2,)``, ``reset_episode()`` and the
torch ``state_dict()`` / ``load_state_dict()``, and expose ``R_hat``, ``v``, ``sigma``.
"""

from bipedrl.control.compensator.anfis import Anfis, partition
from bipedrl.control.compensator.distribute import distribute, distribution_matrix
from bipedrl.control.compensator.garic import GaricCompensator, GaricConfig, bench_step, sam_sigma
from bipedrl.control.compensator.pi import PICompensator, PIConfig

__all__ = [
    "Anfis",
    "GaricCompensator",
    "GaricConfig",
    "PICompensator",
    "PIConfig",
    "bench_step",
    "distribute",
    "distribution_matrix",
    "partition",
    "sam_sigma",
]
