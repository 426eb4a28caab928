"""Which foot supports the robot, from the sole sensors, with hysteresis (Sect. 4.1).

A foot is in contact once its normal force rises above ``on`` and stays so until
it falls below ``off`` (``off < on``), so sensor noise and the pad's small
rebounds do not make the support flicker at touch-down and lift-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bipedrl.state import Support


@dataclass
class SupportDetector:
    on: float = 50.0
    """Normal force above which a foot is in contact, N."""
    off: float = 20.0
    """Normal force below which a foot leaves contact, N."""
    contact: np.ndarray = field(default_factory=lambda: np.array([True, True]))
    """(2,) current contact of [left, right]."""

    def __post_init__(self) -> None:
        if not self.off < self.on:
            raise ValueError(f"hysteresis needs off < on, got off={self.off}, on={self.on}")

    def reset(self, contact: tuple[bool, bool] = (True, True)) -> None:
        self.contact = np.array(contact)

    def update(self, fz: np.ndarray) -> Support:
        """``fz`` (2,) normal force of [left, right], N -> the support."""
        c = self.contact  # in Python floats: this runs every control step
        f0, f1 = fz.tolist()
        c0, c1 = c.tolist()
        left = f0 > (self.off if c0 else self.on)
        right = f1 > (self.off if c1 else self.on)
        c[0], c[1] = left, right
        if left:
            return "double" if right else "left"
        return "right" if right else "none"


class DebouncedContact:
    """Contact of each foot with hysteresis *and* a debounce: a foot changes state once its
    normal force has stayed beyond the threshold of the other state (above ``on`` to land,
    below ``off`` to lift) for ``debounce`` control steps (the q_ref generators' phase logic,
    where a 1 ms flicker must not re-latch a foot)."""

    def __init__(self, on: float, off: float, debounce: int):
        if not off < on:
            raise ValueError(f"hysteresis needs off < on, got off={off}, on={on}")
        if debounce < 1:
            raise ValueError(f"debounce must be >= 1 control step, got {debounce}")
        self.on, self.off, self.debounce = on, off, debounce
        self.contact = np.array([True, True])
        self._count = np.zeros(2, dtype=int)

    def reset(self, contact=(True, True)) -> None:
        self.contact = np.array(contact, dtype=bool)
        self._count[:] = 0

    def update_foot(self, i: int, fz: float) -> bool:
        """One foot's step: its normal force ``fz`` (N) -> whether its contact changed (the
        callers that act on a change before the other foot is updated loop over the feet)."""
        change = (fz > self.on) if not self.contact[i] else (fz < self.off)
        self._count[i] = self._count[i] + 1 if change else 0
        if self._count[i] < self.debounce:
            return False
        self.contact[i] = not self.contact[i]
        self._count[i] = 0
        return True

    def update(self, fz: np.ndarray) -> tuple[list[int], list[int]]:
        """``fz`` (2,) normal forces, N -> (feet that touched down, feet that lifted off)."""
        landed: list[int] = []
        lifted: list[int] = []
        for i in (0, 1):
            if self.update_foot(i, fz[i]):
                (landed if self.contact[i] else lifted).append(i)
        return landed, lifted


