"""The references the controller tracks, step by step: a standing posture or the nominal gait
(:class:`~bipedrl.state.Reference` per control step k)."""

from __future__ import annotations

import math

import numpy as np

from bipedrl.gait.nominal import NominalGait
from bipedrl.state import Reference


class StandReference:
    """A constant posture (the ``stand`` gait); ``zmp0`` is set once the robot is placed."""

    phase = "stand"

    def __init__(self, q0: np.ndarray):
        self.ref = Reference(q0=q0, dq0=np.zeros_like(q0), ddq0=np.zeros_like(q0))
        self.step_length_m = math.nan
        self.step_period_s = math.nan
        self.duration = math.nan

    def at(self, k: int) -> Reference:
        return self.ref

    def phase_at(self, k: int) -> str:
        return "stand"


class GaitReference:
    """Sample k of a :class:`NominalGait`, with the nominal ZMP moved onto the inclined ground.

    The gait is planned on flat ground; on a slope the plant places the robot rotated by R_gw
    about ``pivot`` (the support foot's sole origin at t = 0), so the nominal ZMP 0_zmp is
    rotated the same way. Past the end of the gait the last sample is held at rest.
    """

    def __init__(self, gait: NominalGait, R_gw: np.ndarray | None = None,
                 pivot: np.ndarray | None = None):
        self.gait = gait
        n = len(gait.t)
        R = np.eye(3) if R_gw is None else R_gw
        p = np.zeros(3) if pivot is None else np.asarray(pivot, float)
        z = np.column_stack([gait.zmp_model, np.zeros(n)])  # (n, 3) on the flat ground
        # as the plant places the robot: rotate about the pivot, then onto the plane
        self.zmp0 = (p + (z - p) @ R.T - float(R[:, 2] @ p) * R[:, 2])[:, :2]  # (n, 2) world
        self.phase = ["ssp" if str(x) in ("left", "right") else "dsp" for x in gait.support]
        F0 = gait.F0_landing.reshape(n, 2, 3) @ R.T  # force and moment rotated with the ground
        F0 = F0.reshape(n, 6)
        self._refs = [
            Reference(q0=gait.q0[k], dq0=gait.dq0[k], ddq0=gait.ddq0[k], zmp0=self.zmp0[k],
                      sole_forces0=gait.sole_forces0[k], F0_landing=F0[k],
                      support=str(gait.support[k]))  # type: ignore[arg-type]
            for k in range(n)
        ]
        last = self._refs[-1]
        self._rest = Reference(q0=last.q0, dq0=np.zeros(18), ddq0=np.zeros(18), zmp0=last.zmp0,
                               sole_forces0=last.sole_forces0, support=last.support)
        self.step_length_m = float(gait.step_length_m)
        self.step_period_s = float(gait.step_period_s)
        self.duration = float(gait.t[-1] + (gait.t[1] - gait.t[0])) if n > 1 else 0.0

    def at(self, k: int) -> Reference:
        return self._refs[k] if k < len(self._refs) else self._rest

    def phase_at(self, k: int) -> str:
        return self.phase[min(k, len(self.phase) - 1)]

    def heel_strikes(self) -> np.ndarray:
        """Times of the nominal heel strikes in the gait, s."""
        return np.asarray(getattr(self.gait, "heel_strike_times", []), float)


__all__ = ["GaitReference", "StandReference"]
