"""P2 as a term of the hybrid sum: the measured ΔM and R → the learner (or PI) → joints.

The compensator's inputs come from the sensors only (State) and the nominal reactions
(Reference): ΔM = M − M0 with M the moment of the measured sole forces about the nominal ZMP
0_zmp (M_x = Σ F_i (y_i − y0), M_y = −Σ F_i (x_i − x0); M0 ≈ 0 since 0_zmp is where the
nominal moments vanish), R = 1 when |ZMP − 0_zmp| exceeds ``zmp_error_limit``
(:func:`bipedrl.balance.reinforcement.reinforcement`). P_dr (2,) about the ZMP axes goes to
the powered joints by eq. 9 / 10 (:mod:`.distribute`).
"""

from __future__ import annotations

import math

import numpy as np

from bipedrl.balance.reinforcement import reinforcement
from bipedrl.control.compensator.distribute import SUPPORTS, distribution_matrix
from bipedrl.jit import leaf_kernel
from bipedrl.state import Reference, State


@leaf_kernel
def _inputs(f, corners, zmp0, q, q0, dq, dq0, dM, track):  # pragma: no cover - compiled
    """|ZMP − 0_zmp| (nan without contact), returned; ΔM into ``dM`` (2,) and
    [rms(q − q0), rms(q̇ − q̇0)] into ``track`` (2,): :func:`~bipedrl.balance.zmp.zmp_world`,
    ΔM of eq. 9 (``tests/reference_kernels.moment_deviation``) and the tracking errors in one
    compiled pass (the arrays written into, not returned: boxing one costs ≈ 0.4 µs)."""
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
    dM[0], dM[1] = mx, my
    track[0], track[1] = math.sqrt(e2 / n), math.sqrt(ed2 / n)
    return err


class Compensator:
    """P2: ΔM -> P_dr (learner or PI) -> joint torques (eq. 9 / 10)."""

    def __init__(self, learner, mode: str, zmp_error_limit: float, graded: bool = False,
                 learn: bool = True):
        self.learner = learner
        self.mode = mode
        self.limit = zmp_error_limit
        self.graded = graded
        self.learn = learn
        """False: the learner is frozen (no weight change, no exploration: σ = 0)."""
        self._D = {s: distribution_matrix(mode, s) for s in SUPPORTS}  # type: ignore[arg-type]
        """D (18, 2) of eq. 9 / 10 by support, read-only (:func:`.distribute.distribute`'s
        matrices, taken once: its cached lookup and conversion were ≈ 1 µs a step)."""
        self.R = 0.0
        self.P_dr = np.zeros(2)
        self._e = np.zeros(2)  # the critic's last tracking-error input
        self.pause_nominal_double = True
        """Pause while the nominal phase is double support and the robot is not (off under
        q_ref, whose phases follow the sensors: :mod:`bipedrl.control.p2_gate`)."""
        self.learns = bool(learner.has_critic)
        """The learner has a critic: R̂, v, σ to record (GARIC; the PI has none)."""

    def torques(self, state: State, ref: Reference,
                zmp0: np.ndarray | None = None) -> np.ndarray:
        """P̂2 (18,) N·m; ΔM and the ZMP error about ``zmp0`` (2,) (None: ``ref.zmp0``; the
        gate of :mod:`bipedrl.control.p2_gate` passes q_ref's p_d)."""
        if state.support == "none" or (self.pause_nominal_double and ref.support == "double"
                                        and state.support != "double"):
            # No contact, or the nominal weight transfer to a foot that has not landed yet:
            # the nominal ZMP then moves towards a foot that carries nothing, and joint torques
            # of the support leg cannot put it there (measured: chasing it saturated the ankle
            # at 400 N·m and threw the robot off the ground at heel strike). P2 pauses; the
            # landing itself is the impact controller's part (P3, eq. 11–14).
            self.R = math.nan
            return np.zeros(18)
        dM, track = np.empty(2), np.empty(2)  # new each step (the learner keeps them)
        err = _inputs(state.sole_forces, state.corner_points,
                      ref.zmp0 if zmp0 is None else zmp0, state.q, ref.q0,
                      state.dq, ref.dq0, dM, track)
        self.R = reinforcement(err, self.limit, self.graded)
        self._e = track
        self.P_dr = self.learner.step(dM, track, self.R, self.learn)
        return self._D[state.support] @ self.P_dr  # eq. 9 / 10: distribute(P_dr, mode, support)

    @property
    def signals(self) -> tuple[float, float, float, float]:
        """(R, R̂, v, σ) of the last step; R̂, v, σ are nan for a compensator without a critic
        (the PI) and on a step where P2 paused (R nan: the learner did not run)."""
        if not self.learns or not math.isfinite(self.R):
            return (self.R, math.nan, math.nan, math.nan)
        R_hat, v, sigma = self.learner.critic_signals()
        return (self.R, R_hat, v, sigma)

    def reset_episode(self) -> None:
        self.learner.reset_episode()

    def end_episode(self, fell: bool) -> None:
        """Close the learner's last interval (a fall ends the TD chain, Sect. 4.2)."""
        self.learner.end_episode(self._e, fell, self.learn)
