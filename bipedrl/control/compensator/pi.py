"""Conventional compensator of dynamic reactions (the paper's ref. [27], Sect. 4.2): PI of ΔM.

    P_dr = −(Kp·ΔM + Ki·∫ΔM dt)      per axis x, y (N·m)

Anti-windup by clamping: the integral term Ki·∫ΔM dt is kept within ±p_max and the output
within ±p_max. Same call signature as the learner (:class:`~.garic.GaricCompensator`), so the
hybrid controller can swap them; it ignores the tracking errors and the penalty.
Sign: ΔM is the deviation of the ground-reaction moment, and a positive P_dr raises that moment
(see :mod:`.distribute`), so the minus signs make this negative feedback.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping

import numpy as np

from bipedrl.control.compensator.garic import load_arrays
from bipedrl.control.compensator.settings import PIConfig


class PICompensator:
    """PI of ΔM (2,) N·m → P_dr (2,) N·m, with the integral term in its state dict."""

    has_critic = False
    """No R̂, v, σ to record (the learner's are; metrics leave them empty)."""

    def __init__(self, config: PIConfig | None = None, dt: float = 0.001):
        self.config = config or PIConfig()
        if not dt > 0.0:
            raise ValueError(f"PICompensator dt must be > 0 s, got {dt}")
        self.dt = dt  # s, the control period (the integral advances by ΔM·dt each step)
        self._I = np.zeros(2)  # Ki∫ΔM, N·m
        self.R_hat = 0.0  # no learner: the logged learning signals are 0
        self.v = 0.0
        self.sigma = 0.0

    def reset_episode(self) -> None:
        """Clear the integral (a PI has no learning to keep)."""
        self._I.fill(0.0)

    def end_episode(self, e: np.ndarray | None = None, fell: bool = False,
                    learn: bool = True) -> None:
        """Nothing to close (same interface as the learner's)."""

    def state_dict(self) -> OrderedDict:
        """The integral term, named as torch's state dict of the module it once was."""
        out: OrderedDict = OrderedDict(integral_term=self._I.copy())
        out._metadata = OrderedDict({"": {"version": 1}})  # type: ignore[attr-defined]
        return out

    def load_state_dict(self, state: Mapping[str, object], strict: bool = True) -> None:
        """Continue from a saved :meth:`state_dict` (numpy arrays or torch tensors)."""
        load_arrays(state, {"integral_term": self._I}, strict)

    def step(self, dM: np.ndarray, e: np.ndarray | None = None, R: float = 0.0,
             learn: bool = True) -> np.ndarray:
        """P_dr (2,) N·m for ΔM (2,) N·m; ``e``, ``R`` and ``learn`` are ignored."""
        cfg = self.config
        dM = np.asarray(dM, dtype=float)
        I = self._I
        I += cfg.ki * self.dt * dM
        np.clip(I, -cfg.p_max, cfg.p_max, out=I)  # anti-windup
        return np.clip(-(cfg.kp * dM + I), -cfg.p_max, cfg.p_max)
