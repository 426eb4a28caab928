"""The hybrid controller of Fig. 4: P = P1 + P2 + K·P3, with q_ref in place of q0 (Sect. 4.4).

* P1 — trajectory tracking: computed torque, eq. 3 (:mod:`bipedrl.control.tracking`), or the
  stand-in joint PD (:mod:`bipedrl.control.pd`);
* P2 — compensator of the dynamic reactions at the ZMP (Sect. 4.2): a learner (GARIC) or a
  PI of ΔM recommends P_dr about the ZMP axes (joints 1′, 2′), displaced to powered joints by
  eq. 9 / 10 (:mod:`bipedrl.control.compensator`);
* P3 — impact-force PI at the landing foot (eq. 11–14), switched by K
  (:mod:`bipedrl.control.impact`);
* q_ref — the reference P1 tracks (:mod:`bipedrl.control.qref`);
* the residual — a trained policy's offsets on q_ref's output (:mod:`bipedrl.control.residual`,
  issue 28), ``hybrid_residual`` only.

What each term does, by mix (conf/controller/):

* ``tracking``: τ = P1(q0);
* ``tracking_pi``, ``tracking_rl``: τ = P1(q0) + P2 — P2's torques added to P1's;
* ``tracking_impact``: τ = P1(q0) + K·P3 — P3's torques added to P1's;
* ``hybrid``, ``hybrid_weight``: τ = P1(q_ref) — P2 and P3 act *through
  q_ref*: P2's torques are absorbed into the ankle references
  (:meth:`~bipedrl.control.base.QRef.absorb_p2`), P3's wrench into the landing foot's target
  (:meth:`~bipedrl.control.base.QRef.absorb_p3`), both in the next step's q_ref; P2 is gated
  by the sensed phase (:mod:`bipedrl.control.p2_gate`) and regulates the ZMP to q_ref's
  desired ZMP p_d;
* ``hybrid_residual``: ``hybrid`` with a learned residual (:mod:`bipedrl.control.residual`)
  adding bounded offsets to q_ref's output each step — to p_d (P2's target ZMP) and to the
  four ankle references — before P1 and P2 read them; zero offsets leave ``hybrid`` to the bit.

Added as torques beside P1(q_ref), P2 and P3 fought P1's tracking and threw the walk at the
first landing (P2 alone fell at 4.7–4.9 s, P3 alone at 6.3 s).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from bipedrl.control.base import Learner, QRef, Term, Tracking
from bipedrl.state import Reference, State

if TYPE_CHECKING:
    from bipedrl.control.impact import ImpactController
    from bipedrl.control.residual import Residual


class HybridController:
    """P = P1 + P2 + K·P3 (module docstring): one ``torques(state, ref)`` like each of its
    terms (P3 carries its switch K itself: zero torque while K = 0).

    With ``qref`` every term gets q_ref, q̇_ref, q̈_ref in place of q0, q̇0, q̈0 (the model is
    updated here once, before q_ref is solved, so P1 must be built with
    ``update_model=False``; P2 is then wrapped in
    :class:`~bipedrl.control.p2_gate.GatedCompensator`), and P2's and P3's outputs go into
    q_ref instead of the sum."""

    def __init__(self, P1: Tracking, P2: Learner | None = None,
                 P3: ImpactController | None = None, qref: QRef | None = None,
                 residual: Residual | None = None):
        self.P1 = P1
        self.P2 = P2
        self.P3 = P3
        self.qref = qref
        self.ref: Reference | None = None  # the reference of the last step (q_ref when on)
        self.tau_P1 = np.zeros(18)  # P1's part of the last step, N·m
        self.residual = residual
        if qref is not None:  # P2 takes q_ref's own ankle loop in single support
            qref.p2_in_mix = P2 is not None

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        qref = self.qref
        if qref is not None:  # Sect. 4.4: q_ref in place of q0
            qref.model.update(state)
            ref = qref.reference(state, ref)
            if self.residual is not None:  # the modern P2: bounded offsets (zero: no change)
                ref = self.residual.apply(state, ref, qref)
        self.ref = ref
        tau = self.tau_P1 = self.P1.torques(state, ref)  # also updates the shared model
        if self.P2 is not None:
            t2 = self.P2.torques(state, ref)
            if qref is not None:
                qref.absorb_p2(t2)  # into the ankle references of the next q_ref
            else:
                tau = tau + t2
        if self.P3 is not None:
            if qref is not None:  # its wrench into the landing foot's target (no torques)
                self.P3.update(state, ref)
                qref.absorb_p3(self.P3.foot, self.P3.F_c)
            else:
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

    def applied(self, tau: np.ndarray) -> None:
        """The torques (18,) the plant received this step (saturated): P1's model-error
        observer reads them (:meth:`~bipedrl.control.tracking.ComputedTorque.applied`)."""
        self.P1.applied(tau)

    def reset_episode(self) -> None:
        self.P1.reset_episode()
        if self.P2 is not None:
            self.P2.reset_episode()
        if self.P3 is not None:
            self.P3.reset_episode()
        if self.qref is not None:
            self.qref.reset_episode()
        if self.residual is not None:
            self.residual.reset_episode()


__all__ = ["HybridController", "QRef", "Term"]
