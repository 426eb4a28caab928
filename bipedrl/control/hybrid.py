"""The hybrid controller of Fig. 4: P = P1 + P2 + K·P3.

* P1 — trajectory tracking: computed torque, eq. 3 (:mod:`bipedrl.control.tracking`), or the
  stand-in joint PD (:mod:`bipedrl.control.pd`);
* P2 — compensator of the dynamic reactions at the ZMP (Sect. 4.2): a learner (GARIC) or a
  PI of ΔM recommends P_dr about the ZMP axes (joints 1′, 2′), displaced to powered joints by
  eq. 9 / 10 (:mod:`bipedrl.control.compensator`);
* P3 — impact-force PI at the landing foot (eq. 11–14), switched by K
  (:mod:`bipedrl.control.impact`).

Each term is a small object with ``torques(state, ref) -> (18,)`` (N·m, URDF order); this
module is only their sum.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from bipedrl.control.compensator.term import Compensator
from bipedrl.state import Reference, State


class Term(Protocol):
    def torques(self, state: State, ref: Reference) -> np.ndarray: ...


class HybridController:
    """P = P1 + P2 + K·P3: one ``torques(state, ref)`` like each of its terms (P3 carries its
    switch K itself: zero torque while K = 0)."""

    def __init__(self, P1: Term, P2: Compensator | None = None, P3=None):
        self.P1 = P1
        self.P2 = P2
        self.P3 = P3

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        tau = self.P1.torques(state, ref)  # also updates the shared model for this step
        if self.P2 is not None:
            tau = tau + self.P2.torques(state, ref)
        if self.P3 is not None:
            tau = tau + self.P3.torques(state, ref)
        return tau

    def signals(self) -> tuple[float, float, float, float]:
        """(R, R̂, v, σ) for the metrics; nan where no learner runs."""
        if self.P2 is None:
            return (math.nan,) * 4
        return self.P2.signals

    def end_episode(self, fell: bool) -> None:
        """The episode is over (``fell``: by a fall): the learner closes its last interval."""
        if self.P2 is not None:
            self.P2.end_episode(fell)

    def reset_episode(self) -> None:
        if self.P2 is not None:
            self.P2.reset_episode()
        if self.P3 is not None:
            self.P3.reset_episode()
