"""Conventional compensator of dynamic reactions (the paper's ref. [27], Sect. 4.2): PI of ΔM.

    P_dr = −(Kp·ΔM + Ki·∫ΔM dt)      per axis x, y (N·m)

Anti-windup by clamping: the integral term Ki·∫ΔM dt is kept within ±p_max and the output
within ±p_max. Same call signature as the learner (:class:`~.garic.GaricCompensator`), so the
hybrid controller can swap them; it ignores the tracking errors and the penalty.
Sign: ΔM is the deviation of the ground-reaction moment, and a positive P_dr raises that moment
(see :mod:`.distribute`), so the minus signs make this negative feedback.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn


@dataclass
class PIConfig:
    """Gains of the PI compensator of ΔM^(zmp)."""

    kp: float = 0.5
    """Kp, proportional gain, N·m of P_dr per N·m of ΔM (dimensionless), ≥ 0."""
    ki: float = 5.0
    """Ki, integral gain, 1/s, ≥ 0."""
    dt: float = 0.001
    """Control period, s (the integral is advanced by ΔM·dt each step)."""
    p_max: float = 40.0
    """N·m; clamp of the integral term and of the output per axis (anti-windup)."""

    def __post_init__(self) -> None:
        for key in ("kp", "ki"):
            if getattr(self, key) < 0.0:
                raise ValueError(f"PIConfig.{key} must be ≥ 0, got {getattr(self, key)}")
        for key in ("dt", "p_max"):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"PIConfig.{key} must be > 0, got {getattr(self, key)}")


class PICompensator(nn.Module):
    """PI of ΔM (2,) N·m → P_dr (2,) N·m, with the integral term in a buffer (state_dict)."""

    integral_term: torch.Tensor  # buffer (declared for type checkers)

    def __init__(self, config: PIConfig | None = None):
        super().__init__()
        self.config = config or PIConfig()
        self.register_buffer("integral_term", torch.zeros(2, dtype=torch.float64))  # Ki∫ΔM, N·m
        self._I = self.integral_term.numpy()
        self.R_hat = 0.0  # no learner: the logged learning signals are 0
        self.v = 0.0
        self.sigma = 0.0

    def reset_episode(self) -> None:
        """Clear the integral (a PI has no learning to keep)."""
        self._I.fill(0.0)

    def end_episode(self, e: np.ndarray | None = None, fell: bool = False,
                    learn: bool = True) -> None:
        """Nothing to close (same interface as the learner's)."""

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        out = super().load_state_dict(state_dict, strict=strict, assign=assign)
        self._I = self.integral_term.numpy()
        return out

    def step(self, dM: np.ndarray, e: np.ndarray | None = None, R: float = 0.0,
             learn: bool = True) -> np.ndarray:
        """P_dr (2,) N·m for ΔM (2,) N·m; ``e``, ``R`` and ``learn`` are ignored."""
        cfg = self.config
        dM = np.asarray(dM, dtype=float)
        I = self._I
        I += cfg.ki * cfg.dt * dM
        np.clip(I, -cfg.p_max, cfg.p_max, out=I)  # anti-windup
        return np.clip(-(cfg.kp * dM + I), -cfg.p_max, cfg.p_max)
