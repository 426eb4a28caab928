"""The hybrid controller of Fig. 4: P = P1 + P2 + K·P3.

* P1 — trajectory tracking: computed torque, eq. 3 (:mod:`bipedrl.control.tracking`), or the
  stand-in joint PD (:mod:`bipedrl.control.pd`);
* P2 — compensator of the dynamic reactions at the ZMP (Sect. 4.2): a learner (GARIC) or a
  PI of ΔM recommends P_dr about the ZMP axes (joints 1′, 2′), displaced to powered joints by
  eq. 9 / 10 (:mod:`bipedrl.control.compensator`);
* P3 — impact-force PI at the landing foot (eq. 11–14), switched by K
  (:mod:`bipedrl.control.impact`).

The compensator's inputs come from the sensors only (State) and the nominal reactions
(Reference): ΔM = M − M0 with M the moment of the measured sole forces about the nominal ZMP
0_zmp (M_x = Σ F_i (y_i − y0), M_y = −Σ F_i (x_i − x0); M0 ≈ 0 since 0_zmp is where the
nominal moments vanish), R = 1 when |ZMP − 0_zmp| exceeds ``zmp_error_limit``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Protocol

import numpy as np

from bipedrl.jit import kernel
from bipedrl.state import Reference, State


class Term(Protocol):
    def torques(self, state: State, ref: Reference) -> np.ndarray: ...


def zmp_of(state: State) -> np.ndarray:
    """(2,) ZMP of the measured sole forces (both feet), world x, y; nan without contact."""
    f = state.sole_forces.reshape(-1)
    F = f.sum()
    if F <= 0.0:
        return np.full(2, math.nan)
    return f @ state.corner_points.reshape(-1, 3)[:, :2] / F


def moment_deviation(state: State, zmp0: np.ndarray) -> np.ndarray:
    """ΔM (2,) N·m: moment of the measured sole forces about the nominal ZMP 0_zmp,
    about +x and +y (the nominal moment there is zero by definition of 0_zmp)."""
    f = state.sole_forces.reshape(-1)  # (8,)
    r = state.corner_points.reshape(-1, 3)[:, :2] - zmp0  # (8, 2)
    return np.array([f @ r[:, 1], -(f @ r[:, 0])])


@kernel
def _inputs(f, corners, zmp0, q, q0, dq, dq0):  # pragma: no cover - compiled
    """(|ZMP − 0_zmp| (nan without contact), ΔM (2,), [rms(q − q0), rms(q̇ − q̇0)] (2,)):
    :func:`zmp_of`, :func:`moment_deviation` and the tracking errors in one compiled pass."""
    F = 0.0
    zx = zy = 0.0
    mx = my = 0.0
    for s in range(2):
        for c in range(4):
            fi = f[s, c]
            x, y = corners[s, c, 0], corners[s, c, 1]
            F += fi
            zx += fi * x
            zy += fi * y
            mx += fi * (y - zmp0[1])
            my -= fi * (x - zmp0[0])
    err = math.hypot(zx / F - zmp0[0], zy / F - zmp0[1]) if F > 0.0 else math.nan
    e2 = ed2 = 0.0
    n = q.shape[0]
    for i in range(n):
        e2 += (q[i] - q0[i]) ** 2
        ed2 += (dq[i] - dq0[i]) ** 2
    return err, np.array((mx, my)), np.array((math.sqrt(e2 / n), math.sqrt(ed2 / n)))


def reinforcement(err: float, limit: float, graded: bool = False) -> float:
    """External reinforcement R of Sect. 4.2 for a ZMP error |err| (m): the paper's binary
    penalty (1 above ``limit``), or graded, min(err/limit, 2); a nan error (no contact) is the
    full penalty."""
    if not math.isfinite(err):
        return 2.0 if graded else 1.0
    if graded:
        return min(err / limit, 2.0)
    return float(err > limit)


class Compensator:
    """P2: ΔM -> P_dr (learner or PI) -> joint torques (eq. 9 / 10)."""

    def __init__(self, learner, mode: str, zmp_error_limit: float, graded: bool = False):
        from bipedrl.control.compensator import distribute

        self.learner = learner
        self.mode = mode
        self.limit = zmp_error_limit
        self.graded = graded
        self._distribute = distribute
        self.R = 0.0
        self.P_dr = np.zeros(2)
        self.pause_nominal_double = True  # pause while the nominal phase is double support

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        if state.support == "none" or (self.pause_nominal_double and ref.support == "double"
                                        and state.support != "double"):
            # No contact, or the nominal weight transfer to a foot that has not landed yet:
            # the nominal ZMP then moves towards a foot that carries nothing, and joint torques
            # of the support leg cannot put it there (measured: chasing it saturated the ankle
            # at 400 N·m and threw the robot off the ground at heel strike). P2 pauses; the
            # landing itself is the impact controller's part (P3, eq. 11–14).
            self.R = math.nan
            return np.zeros(18)
        err, dM, track = _inputs(state.sole_forces, state.corner_points, ref.zmp0, state.q,
                                 ref.q0, state.dq, ref.dq0)
        self.R = reinforcement(err, self.limit, self.graded)
        self.P_dr = self.learner.step(dM, track, self.R)
        return self._distribute(self.P_dr, self.mode, state.support)  # type: ignore[arg-type]

    @property
    def signals(self) -> tuple[float, float, float, float]:
        """(R, R̂, v, σ) of the last step."""
        ln = self.learner
        return (self.R, float(getattr(ln, "R_hat", math.nan)), float(getattr(ln, "v", math.nan)),
                float(getattr(ln, "sigma", math.nan)))

    def reset_episode(self) -> None:
        self.learner.reset_episode()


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

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        if self.qref is not None:  # Sect. 4.4: q_ref in place of q0
            self.qref.m.update(state)
            ref = self.qref.reference(state, ref)
        self.ref = ref
        tau = self.tau_P1 = self.P1.torques(state, ref)  # also updates the shared model
        if self.P2 is not None:
            tau = tau + self.P2.torques(state, ref)
        if self.split is not None:  # zero unless both feet carry load
            ref3 = ref if self.qref is None else dataclasses.replace(ref, zmp0=self.qref.p_d)
            tau = tau + self.split.torques(state, ref3)
        if self.P3 is not None:
            tau = tau + self.P3.torques(state, ref)
        return tau

    def signals(self) -> tuple[float, float, float, float]:
        """(R, R̂, v, σ) for the metrics; nan where no learner runs."""
        if self.P2 is None:
            return (math.nan,) * 4
        return self.P2.signals

    def reset_episode(self) -> None:
        if self.P2 is not None:
            self.P2.reset_episode()
        if self.P3 is not None:
            self.P3.reset_episode()
        if self.qref is not None:
            self.qref.reset_episode()
        if self.split is not None:
            self.split.reset_episode()
