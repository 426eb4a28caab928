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

    With ``qref`` (Sect. 4.4, :mod:`bipedrl.control.qref`) P1 and P2 get q_ref, q̇_ref, q̈_ref
    in place of q0, q̇0, q̈0 (the model is updated here once, before q_ref is solved, so P1
    must be built with ``update_model=False``). With ``split``
    (:mod:`bipedrl.control.double_support`) double support is handled at the force level:
    P2 pauses while both feet carry load and the per-foot wrench PI acts instead."""

    def __init__(self, P1: Term, P2: Compensator | None = None, P3=None, qref=None,
                 split=None):
        self.P1 = P1
        self.P2 = P2
        self.P3 = P3
        self.qref = qref
        self.split = split
        self.ref: Reference | None = None  # the reference of the last step (q_ref when on)
        self.k_p2 = 1.0  # P2's weight (1 outside double support when ``split`` is on)
        self.tau_P2 = np.zeros(18)  # P2's last computed torque, N·m
        self.dt_fade = 1e-3 / max(split.cfg.p2_fade, 1e-3) if split is not None else 1e-3 / 0.03
        if P2 is not None and (qref is not None or split is not None):
            P2.pause_nominal_double = False  # the phase follows the sensors, not the clock

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        if self.qref is not None:
            self.qref.m.update(state)
            ref = self.qref.reference(state, ref)
        self.ref = ref
        tau = self.P1.torques(state, ref)  # also updates the shared model for this step
        tau1 = tau
        sensed = self.split is not None or self.qref is not None
        double = sensed and state.support == "double"
        if self.P2 is not None:
            s2 = state
            if sensed:
                # P2 acts on the foot that carries the robot and fades out as the other one takes
                # its share: weight k = 1 − F_min/(0.3 ΣF) (0 past a 30 % share). An abrupt pause
                # at the nominal or the measured touch-down dropped its ≈ 100 N·m at once (the
                # body fell onto the support pad, 1.6 kN); its double-support distribution to
                # both legs rocked the landing foot off a light first contact.
                fz = state.foot_normal_force()
                keep = self.qref is not None and self.qref.cfg.p2_in_double
                if double:
                    w = 1.0 if keep else float(np.clip(1.0 - fz.min() / (0.3 * fz.sum()),
                                                       0.0, 1.0))
                    s2 = dataclasses.replace(state, support="left" if fz[0] >= fz[1] else "right")
                else:
                    w = 1.0
                if self.qref is not None:
                    w *= self.qref.p2_weight
                # rate-limited (a switch of P2 from ≈ 100 N·m to 0 at the measured touch-down
                # threw the body onto the support pad, 2 kN 40 ms later)
                self.k_p2 += float(np.clip(w - self.k_p2, -self.dt_fade, self.dt_fade))
            if sensed and double and not (self.qref is not None and
                                          self.qref.cfg.p2_in_double):
                # P2's torque is held at its value of the touch-down and fades out: fed the
                # sole forces of the landing foot, its ΔM jumps (≈ 45 N·m for 110 N at 0.4 m)
                # and the PI saturated at 40 N·m within 5 ms, which threw the robot off its
                # support foot (3 kN, measured on flat ground)
                tau = tau + self.k_p2 * self.tau_P2
                self.P2.R = math.nan
            elif self.k_p2 > 0.0:
                ref2 = ref
                if self.qref is not None and self.qref.cfg.zmp_to_p2:  # the ZMP to p_d
                    ref2 = dataclasses.replace(ref, zmp0=self.qref.p_d)
                self.tau_P2 = self.P2.torques(s2, ref2)
                tau = tau + self.k_p2 * self.tau_P2
            else:
                self.P2.R = math.nan
        if self.split is not None:  # zero unless both feet carry load
            ref3 = ref if self.qref is None else dataclasses.replace(ref, zmp0=self.qref.p_d)
            tau = tau + self.split.torques(state, ref3)
        if self.P3 is not None:
            tau = tau + self.P3.torques(state, ref)
        self.tau_P1 = tau1  # (18,) P1's part of the last step, N·m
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
        self.k_p2 = 1.0
        self.tau_P2 = np.zeros(18)
