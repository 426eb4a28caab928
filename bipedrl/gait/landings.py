"""The footsteps of a nominal gait: where and when each foot lands (flat ground, world frame).

Footstep k (1-based) is the k-th nominal heel strike, as ``steps.csv`` numbers its rows: the
walk of ``n_steps`` has n_steps of them, the half-step window one. A height step of the
ground is placed under one of them (:mod:`bipedrl.sim.ground`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedrl.gait.nominal import NominalGait


@dataclass(frozen=True)
class Landing:
    """Footstep ``step`` of a nominal gait. Positions: sole origins on the flat ground, m."""

    step: int
    """1-based, in time order."""
    foot: str
    """The landing foot, ``left`` or ``right``."""
    t: float
    """Nominal heel strike, s."""
    at: np.ndarray
    """(3,) where the foot lands."""
    lift_off: np.ndarray
    """(3,) where the swing that brings it there began."""
    next_landing: np.ndarray | None
    """(3,) where this foot lands next; None: it stays until the end of the gait."""


def landings(gait: NominalGait) -> list[Landing]:
    """Every footstep of ``gait``, in time order."""
    rows = np.clip(np.round(np.asarray(gait.heel_strike_times) / gait.dt).astype(int), 1,
                   len(gait.t) - 1)
    out: list[Landing] = []
    for k, i in enumerate(rows):
        foot = str(gait.swing[i])
        f = 0 if foot == "left" else 1
        j = i - 1  # back to the first row of the single support that ends here
        while j > 0 and gait.support[j - 1] == gait.support[i - 1]:
            j -= 1
        out.append(Landing(k + 1, foot, float(gait.t[i]), gait.foot_pos[i, f].copy(),
                           gait.foot_pos[j, f].copy(), None))
    for k, a in enumerate(out):
        nxt = next((b for b in out[k + 1:] if b.foot == a.foot), None)
        if nxt is not None:
            out[k] = Landing(a.step, a.foot, a.t, a.at, a.lift_off, nxt.at)
    return out
