"""The external reinforcement R of Sect. 4.2 and the balance settings that define it.

R is a penalty: 1 when the ZMP error |ZMP − 0_zmp| exceeds ``zmp_error_limit``, else 0 (the
paper's binary R); ``graded`` (beyond the paper, the "fuzzy external reinforcement" its
conclusion names as future work) is min(|error| / limit, 2). One function serves the
learner (every control step) and the recorder (the ``R`` column, always binary, so that runs
with and without a learner compare on one measure).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

REINFORCEMENTS = ("binary", "graded")


@dataclass
class BalanceConfig:
    """The ZMP safety zone reported in the metrics and the learner's reinforcement."""

    z1_margin: float = 0.025
    """Margin of the safety zone Z1 (Fig. 3b) inward from the support polygon edge, m; the
    ``in_safety_zone`` column reports the ZMP inside it."""
    zmp_error_limit: float = 0.02
    """|ZMP error| above which the external reinforcement R = 1, m."""
    reinforcement: str = "binary"
    """The learner's external reinforcement: ``binary`` (the paper: R = 1 when |ZMP error| >
    zmp_error_limit, else 0) or ``graded`` (R = min(|ZMP error| / limit, 2)). The ``R`` column
    of metrics.csv is always the binary one, so runs compare on one measure."""

    def validate(self) -> None:
        if self.reinforcement not in REINFORCEMENTS:
            raise ValueError(f"BalanceConfig.reinforcement={self.reinforcement!r} is not valid; "
                             f"choose one of: {', '.join(REINFORCEMENTS)}")
        if not self.zmp_error_limit > 0.0:
            raise ValueError(f"BalanceConfig.zmp_error_limit must be > 0 m, "
                             f"got {self.zmp_error_limit}")

    @property
    def graded(self) -> bool:
        return self.reinforcement == "graded"


def reinforcement(err: float, limit: float, graded: bool = False) -> float:
    """External reinforcement R of Sect. 4.2 for a ZMP error |err| (m): the paper's binary
    penalty (1 above ``limit``), or graded, min(err/limit, 2); a nan error (no contact) is the
    full penalty."""
    if not math.isfinite(err):
        return 2.0 if graded else 1.0
    if graded:
        return min(err / limit, 2.0)
    return float(err > limit)
