"""P2 under the phase logic of q_ref (Sect. 4.4): when the compensator acts, on which foot, and
towards which ZMP.

The compensator of :class:`~bipedrl.control.compensator.term.Compensator` pauses while the
*nominal* phase is double support. With q_ref the phases come from the sensors, and P2 is
handed over to q_ref's own ankle loop through the weight transfer:

* P2 regulates the ZMP to q_ref's desired ZMP p_d (``zmp_to_p2``);
* in measured double support its torque is held at the value of the touch-down (fed the
  landing foot's force its ΔM jumps, ≈ 45 N·m for 110 N at 0.4 m, and the PI saturated at
  40 N·m within 5 ms, which threw the robot off its support foot, 3 kN on flat ground),
  weighted by k = 1 − F_min/(0.3 ΣF);
* k changes by at most dt/``fade`` per step (an abrupt pause dropped ≈ 100 N·m at once and the
  body fell onto the support pad, 1.6–2 kN).
"""

from __future__ import annotations

import math

import numpy as np

from bipedrl.control.compensator.term import Compensator
from bipedrl.control.qref import FootholdQRef
from bipedrl.state import Reference, State


def _clip(x: float, lo: float, hi: float) -> float:
    """``np.clip`` of one float (nan stays nan), without numpy's call."""
    return x if x != x else min(max(x, lo), hi)


class GatedCompensator:
    """``torques(state, ref) -> (18,)`` of a compensator P2 gated by the sensed phase of
    ``qref``."""

    def __init__(self, P2: Compensator, qref: FootholdQRef, dt: float = 1e-3,
                 fade: float = 0.03):
        if fade <= 0.0:
            raise ValueError("GatedCompensator fade must be > 0 s")
        self.P2 = P2
        self.qref = qref
        self.step = dt / fade  # largest change of k per control step
        P2.pause_nominal_double = False  # the phase follows the sensors, not the clock
        self.reset_episode()

    def reset_episode(self) -> None:
        self.k = 1.0  # P2's weight
        self.tau = np.zeros(18)  # P2's last computed torque, N·m
        self.P2.reset_episode()

    @property
    def R(self) -> float:
        return self.P2.R

    @property
    def learner(self):
        """The gated compensator's learner (its weights, saved as policy.pt)."""
        return self.P2.learner

    def end_episode(self, fell: bool) -> None:
        self.P2.end_episode(fell)

    @property
    def signals(self) -> tuple[float, float, float, float]:
        return self.P2.signals

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        qref = self.qref
        if state.support == "double":  # held from the touch-down, fading
            fz = state.foot_normal_force()
            f0, f1 = float(fz[0]), float(fz[1])
            w = _clip(1.0 - min(f0, f1) / (0.3 * (f0 + f1)), 0.0, 1.0)
            self.k += _clip(w - self.k, -self.step, self.step)
            self.P2.R = math.nan
            return self.k * self.tau
        self.k += _clip(1.0 - self.k, -self.step, self.step)
        if self.k <= 0.0:
            self.P2.R = math.nan
            return np.zeros(18)
        # the ZMP to p_d (``zmp_to_p2``), else to the reference's 0_zmp
        self.tau = self.P2.torques(state, ref, qref.p_d if qref.cfg.zmp_to_p2 else None)
        # at full weight the torque itself (1.0 · τ is τ to the bit; the caller only reads it)
        return self.tau if self.k == 1.0 else self.k * self.tau


__all__ = ["GatedCompensator"]
