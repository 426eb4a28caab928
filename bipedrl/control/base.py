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
    P2's and P3's actions taken into the next step's reference."""

    model: RobotModel
    """The controller's model (updated once a step by the caller, before :meth:`reference`)."""
    p_d: np.ndarray
    """(2,) the desired ZMP q_ref asks of the ground, m (P2 regulates the ZMP to it)."""
    p2_in_mix: bool
    """A P2 is in the mix: it takes q_ref's own ankle loop in single support."""

    def reference(self, state: State, ref: Reference) -> Reference: ...

    def absorb_p2(self, tau_p2: np.ndarray) -> None:
        """P2's torques (18,) N·m into the ankle references."""

    def absorb_p3(self, foot: int, F_c: np.ndarray) -> None:
        """P3's corrective wrench (6,) on ``foot`` (−1: none) into that foot's target."""

    def reset_episode(self) -> None: ...


__all__ = ["Learner", "QRef", "Term", "Tracking"]
