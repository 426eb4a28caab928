"""The interfaces of Fig. 4's parts: a controller :class:`Term` (P1, P2, P3) and the
:class:`QRef` that replaces q0 (Sect. 4.4)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from bipedrl.state import Reference, State

if TYPE_CHECKING:
    from bipedrl.model.dynamics import RobotModel


class Term(Protocol):
    """A term of the sum P = P1 + P2 + K·P3: joint torques (18,) N·m, URDF order."""

    def torques(self, state: State, ref: Reference) -> np.ndarray: ...


class Tracking(Term, Protocol):
    """P1: tracks ``ref`` (q0, or q_ref); told the torques the plant received."""

    def applied(self, tau: np.ndarray) -> None: ...

    def reset_episode(self) -> None: ...


class Learner(Term, Protocol):
    """P2: the compensator of the dynamic reactions at the ZMP (Sect. 4.2)."""

    @property
    def signals(self) -> tuple[float, float, float, float]: ...

    @property
    def learner(self): ...

    def reset_episode(self) -> None: ...

    def end_episode(self, fell: bool) -> None: ...


class QRef(Protocol):
    """q_ref (Sect. 4.4): q_ref, q̇_ref, q̈_ref in place of q0, q̇0, q̈0 each control step, with
    P2's and P3's actions taken into the next step's reference. Its quantities below p2_in_mix
    are what a learned residual observes (:mod:`bipedrl.control.residual`)."""

    model: RobotModel
    """The controller's model (updated once a step by the caller, before :meth:`reference`)."""
    p_d: np.ndarray
    """(2,) the desired ZMP q_ref asks of the ground, m (P2 regulates the ZMP to it)."""
    p2_in_mix: bool
    """A P2 is in the mix: it takes q_ref's own ankle loop in single support."""
    zmp0: np.ndarray
    """(2,) the nominal ZMP 0_zmp at the footholds, m."""
    xi_err: np.ndarray
    """(2,) the measured DCM − ξ_0, m (p_d = 0_zmp + k_dcm (ξ − ξ_0))."""
    ankle: np.ndarray
    """(2, 2) [pitch, roll] corrections of each ankle reference [left, right], rad."""

    @property
    def contact(self) -> np.ndarray:
        """(2,) the debounced contact of [left, right]."""

    def plan_step(self, n: int) -> int:
        """The plan sample control step ``n`` reads (the gait clock's; ``n`` when it is off)."""

    def reference(self, state: State, ref: Reference) -> Reference:
        """q_ref, q̇_ref, q̈_ref of this step in place of ``ref``'s q0, q̇0, q̈0; its arrays (and
        :attr:`p_d`) are q_ref's own, written whole by each step, so a residual may offset
        them in place."""

    def absorb_p2(self, tau_p2: np.ndarray) -> None:
        """P2's torques (18,) N·m into the ankle references."""

    def absorb_p3(self, foot: int, F_c: np.ndarray) -> None:
        """P3's corrective wrench (6,) on ``foot`` (−1: none) into that foot's target."""

    def reset_episode(self) -> None: ...


__all__ = ["Learner", "QRef", "Term", "Tracking"]
