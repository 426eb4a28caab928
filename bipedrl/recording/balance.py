"""Balance columns of the metric rows, computed in batches off the control step (in the writer).

The loop stores raw sensor values (sole forces F1..F4, corner positions, the nominal ZMP);
:func:`derive_balance` fills the ZMP, its error, the support-polygon margin and the
safety-zone flag for a whole batch at once (vectorised).
"""

from __future__ import annotations

import numpy as np

from bipedrl.balance.polygon import CONTACT_MIN_N, signed_distance_batch
from bipedrl.balance.reinforcement import reinforcement
from bipedrl.balance.zmp import zmp_batch
from bipedrl.recording.columns import COL

_F = slice(COL["F1_left"], COL["F4_right"] + 1)  # 8 sensors, left 1..4 then right 1..4
_CX = [COL[f"corner_x_{s}_{k}"] for s in ("left", "right") for k in range(1, 5)]
_CY = [COL[f"corner_y_{s}_{k}"] for s in ("left", "right") for k in range(1, 5)]


def derive_balance(rows: np.ndarray, z1_margin: float, zmp_error_limit: float) -> None:
    """Fill ``zmp_x, zmp_y, zmp_err_x, zmp_err_y, zmp_margin, in_safety_zone, R`` of ``rows``
    (n, N_METRICS) in place. The ZMP is the normal-force-weighted mean of the corners (the
    paper's Sect. 3.3 for both feet together); undefined (nan) without contact. R is the
    external reinforcement of Sect. 4.2 (1 when |ZMP error| > ``zmp_error_limit``), recorded
    for every controller so that runs with and without a learner compare on one measure."""
    if len(rows) == 0:
        return
    F = rows[:, _F]  # (n, 8)
    P = np.stack([rows[:, _CX], rows[:, _CY]], axis=-1)  # (n, 8, 2)
    zmp = zmp_batch(F, P)
    rows[:, COL["zmp_x"]] = zmp[:, 0]
    rows[:, COL["zmp_y"]] = zmp[:, 1]
    rows[:, COL["zmp_err_x"]] = zmp[:, 0] - rows[:, COL["zmp0_x"]]
    rows[:, COL["zmp_err_y"]] = zmp[:, 1] - rows[:, COL["zmp0_y"]]
    foot_on = np.stack([F[:, :4].sum(1), F[:, 4:].sum(1)], axis=1) > CONTACT_MIN_N  # (n, 2)
    mask = np.repeat(foot_on, 4, axis=1)
    margin = signed_distance_batch(P, mask, zmp)
    rows[:, COL["zmp_margin"]] = margin
    with np.errstate(invalid="ignore"):
        rows[:, COL["in_safety_zone"]] = (margin >= z1_margin).astype(float)
        err = np.hypot(rows[:, COL["zmp_err_x"]], rows[:, COL["zmp_err_y"]])
    rows[:, COL["R"]] = [reinforcement(e, zmp_error_limit) for e in err.tolist()]
