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

import dataclasses
import math
from typing import Any, Protocol

import numpy as np

from bipedrl.state import Reference, State


class Term(Protocol):
    def torques(self, state: State, ref: Reference) -> np.ndarray: ...


class HybridController:
    """P = P1 + P2 + K·P3: one ``torques(state, ref)`` like each of its terms (P3 carries its
    switch K itself: zero torque while K = 0).

    With ``qref`` (Sect. 4.4, :mod:`bipedrl.control.qref`) every term gets q_ref, q̇_ref, q̈_ref
    in place of q0, q̇0, q̈0 (the model is updated here once, before q_ref is solved, so P1
    must be built with ``update_model=False``; P2 is then wrapped in
    :class:`~bipedrl.control.p2_gate.GatedCompensator`). ``split``
    (:mod:`bipedrl.control.double_support`) adds the per-foot wrench PI of double support."""

    def __init__(self, P1: Term, P2=None, P3=None, qref=None, split=None):
        self.P1 = P1
        self.P2 = P2
        self.P3 = P3
        self.qref = qref
        self.split = split
        self.ref: Reference | None = None  # the reference of the last step (q_ref when on)
        self.tau_P1 = np.zeros(18)  # P1's part of the last step, N·m
        self.residual: Any = None  # a learned residual on q_ref's output (control/residual.py)
        if qref is not None and P2 is not None:
            qref.p2_on = True

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        if self.qref is not None:  # Sect. 4.4: q_ref in place of q0
            self.qref.m.update(state)
            ref = self.qref.reference(state, ref)
            if self.residual is not None:  # the modern P2: bounded offsets (zero: no change)
                ref = self.residual.apply(state, ref, self.qref)
        self.ref = ref
        tau = self.tau_P1 = self.P1.torques(state, ref)  # also updates the shared model
        if self.P2 is not None:
            t2 = self.P2.torques(state, ref)
            if self.qref is not None and getattr(self.qref, "absorbs_p2", False):
                self.qref.absorb(t2)  # Sect. 4.4: q_ref takes P2's action (footholds q_ref)
            else:
                tau = tau + t2
        if self.split is not None:  # zero unless both feet carry load
            ref3 = ref if self.qref is None else dataclasses.replace(ref, zmp0=self.qref.p_d)
            tau = tau + self.split.torques(state, ref3)
        if self.P3 is not None:
            t3 = self.P3.torques(state, ref)
            if self.qref is not None and getattr(self.qref, "absorbs_p3", False):
                self.qref.absorb_p3(self.P3.foot, self.P3.F_c)  # the landing foot's target
            else:
                tau = tau + t3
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

    def applied(self, tau: np.ndarray) -> None:
        """The torques (18,) the plant received this step (saturated): P1's model-error
        observer reads them (:meth:`~bipedrl.control.tracking.ComputedTorque.applied`)."""
        if hasattr(self.P1, "applied"):
            self.P1.applied(tau)

    def reset_episode(self) -> None:
        if hasattr(self.P1, "reset_episode"):
            self.P1.reset_episode()
        if self.P2 is not None:
            self.P2.reset_episode()
        if self.P3 is not None:
            self.P3.reset_episode()
        if self.qref is not None:
            self.qref.reset_episode()
        if self.residual is not None:
            self.residual.reset_episode()
        if self.split is not None:
            self.split.reset_episode()
