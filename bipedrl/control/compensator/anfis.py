"""ASN (actor) of Sect. 4.2: a zero-order Sugeno ANFIS from ΔM^(zmp) to the recommended P_dr.

Layers (the paper's five):

1. input: u = ΔM / input_scale, dimensionless, ΔM = (ΔMx, ΔMy) in N·m;
2. fuzzification: per input five triangular membership functions NB NS ZE PS PB with
   centres c_0 < … < c_4; each MF peaks (=1) at its centre and falls linearly to 0 at the
   neighbouring centres; NB and PB are shoulders (=1 beyond c_0, c_4). This is a partition of
   unity: Σ_k μ_k(u) = 1 for every real u and every ordered set of centres;
3. rules: 25 rules "if ΔMx is A_i and ΔMy is B_j", firing w_ij = μ_i(u_x)·μ_j(u_y) (product
   t-norm); because both partitions sum to 1, Σ_ij w_ij = 1 and the normalisation layer is the
   identity (it is still written out in :meth:`Anfis.forward`);
4. consequents: zero-order Sugeno, one constant p[o, i, j] per rule and per output o
   (o = 0: P_dr about x, o = 1: P_dr about y), dimensionless, in units of ``torque_scale``;
5. output: P_dr[o] = torque_scale · Σ_ij w_ij p[o, i, j]   (N·m).

Learnable: the MF centres (antecedents, kept ordered) and the
consequents, numpy arrays that the learner in :mod:`.garic` updates in place with hand-derived
gradients (:func:`fuzzify`, :func:`eval_rules`, the compiled :mod:`.kernels`); the tests check
them against torch's autograd on a torch twin of this network (``tests/test_compensator.py``)
and against finite differences. No torch here: a run never imports it.

Expert rule base: P_dr,x = −torque_scale·g(ΔMx), P_dr,y = −torque_scale·g(ΔMy), with the grades
g = (−1, −½, 0, ½, 1) for NB … PB: a torque opposing the moment deviation, growing with it and
saturating at ±torque_scale beyond the shoulders (a saturated proportional law of gain
torque_scale/input_scale).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

MF_LABELS = ("NB", "NS", "ZE", "PS", "PB")
N_MF = 5
N_IN = 2  # ΔMx, ΔMy
N_OUT = 2  # P_dr about x, about y
GRADES = np.array([-1.0, -0.5, 0.0, 0.5, 1.0])  # linguistic grade of NB … PB
MIN_GAP = 0.05  # smallest distance between neighbouring MF centres (normalised units)

RuleBase = Literal["expert", "zero"]
from bipedrl.control.compensator.settings import RULE_BASES  # noqa: E402

# ------------------------------------------------------------------ pure functions


def partition(u: np.ndarray | float, centres: np.ndarray) -> np.ndarray:
    """Triangular partition of unity: μ (…, 5) of the input(s) u (…,) for ordered centres (5,).

    μ_0 = clip((c_1 − u)/(c_1 − c_0)), μ_4 = clip((u − c_3)/(c_4 − c_3)),
    μ_k = clip(min((u − c_{k−1})/(c_k − c_{k−1}), (c_{k+1} − u)/(c_{k+1} − c_k))), clip to [0, 1].
    """
    u = np.asarray(u, dtype=float)[..., None]  # (…, 1)
    c = np.asarray(centres, dtype=float)
    h = np.diff(c)  # (4,)
    if np.any(h <= 0):
        raise ValueError(f"membership centres must be strictly increasing, got {c}")
    rise = (u - c[:-1]) / h  # (…, 4): rising edge of MF k+1 on segment k
    fall = (c[1:] - u) / h  # (…, 4): falling edge of MF k on segment k
    mu = np.empty(u.shape[:-1] + (N_MF,))
    mu[..., 0] = fall[..., 0]
    mu[..., 1:-1] = np.minimum(rise[..., :-1], fall[..., 1:])
    mu[..., -1] = rise[..., -1]
    return np.clip(mu, 0.0, 1.0)


def fuzzify(u: float, c: list[float]) -> tuple[int, float, float]:
    """Fast scalar fuzzification on the partition of :func:`partition`.

    Returns (k, t, inv_h): the input lies on segment k ∈ {0..3} between c_k and c_{k+1}, with
    μ_k = 1 − t, μ_{k+1} = t and all other MFs 0; inv_h = 1/(c_{k+1} − c_k), or 0.0 when u is
    on a shoulder (u ≤ c_0 or u ≥ c_4), where μ does not depend on the centres.
    Derivatives (inside): ∂t/∂c_k = (t − 1)/h, ∂t/∂c_{k+1} = −t/h, ∂t/∂u = 1/h.
    """
    if u <= c[0]:
        return 0, 0.0, 0.0
    if u >= c[4]:
        return 3, 1.0, 0.0
    k = 0
    while u >= c[k + 1]:
        k += 1
    inv_h = 1.0 / (c[k + 1] - c[k])
    return k, (u - c[k]) * inv_h, inv_h


def eval_rules(
    ux: float, uy: float, cx: list[float], cy: list[float], p: np.ndarray
) -> tuple[list[float], tuple]:
    """Normalised ANFIS output y (2,) = Σ_ij w_ij p[:, i, j] and a cache for the gradients
    (``tests/reference_kernels.rule_grads``).

    ``p`` is the (2, 5, 5) consequent array; only the 4 rules around (ux, uy) fire.
    """
    kx, tx, ihx = fuzzify(ux, cx)
    ky, ty, ihy = fuzzify(uy, cy)
    mx0, mx1 = 1.0 - tx, tx
    my0, my1 = 1.0 - ty, ty
    blk = p[:, kx : kx + 2, ky : ky + 2].tolist()  # (2, 2, 2) [o][a][b]
    y = []
    qx = []  # q_a = Σ_b μy_b p[o, a, b], per output
    qy = []  # r_b = Σ_a μx_a p[o, a, b], per output
    for o in range(N_OUT):
        b = blk[o]
        q0 = my0 * b[0][0] + my1 * b[0][1]
        q1 = my0 * b[1][0] + my1 * b[1][1]
        r0 = mx0 * b[0][0] + mx1 * b[1][0]
        r1 = mx0 * b[0][1] + mx1 * b[1][1]
        y.append(mx0 * q0 + mx1 * q1)
        qx.append((q0, q1))
        qy.append((r0, r1))
    return y, (kx, tx, ihx, ky, ty, ihy, mx0, mx1, my0, my1, qx, qy)


def initial_consequents(rule_base: str) -> np.ndarray:
    """(2, 5, 5) normalised consequents: the expert corrective law or all zeros."""
    if rule_base not in RULE_BASES:
        raise ValueError(f"rule_base must be one of {RULE_BASES}, got {rule_base!r}")
    p = np.zeros((N_OUT, N_MF, N_MF))
    if rule_base == "expert":
        p[0] = -GRADES[:, None]  # P_dr,x opposes ΔMx, graded NB..PB
        p[1] = -GRADES[None, :]  # P_dr,y opposes ΔMy
    return p


# ------------------------------------------------------------------ module


class Anfis:
    """Zero-order Sugeno ANFIS ΔM (N·m) → recommended P_dr (N·m), 2 inputs × 5 MFs, 25 rules.

    Learnt (float64 arrays, updated in place): ``centres`` (2, 5) normalised MF centres per
    input, initially GRADES; ``consequents`` (2, 5, 5) [output, MF of ΔMx, MF of ΔMy], in
    torque_scale units. ``input_scale`` and ``torque_scale`` (N·m) are saved with them.
    """

    def __init__(self, input_scale: float, torque_scale: float, rule_base: str = "expert"):
        if input_scale <= 0 or torque_scale <= 0:
            raise ValueError("input_scale and torque_scale must be > 0 N·m")
        self.centres = np.tile(GRADES, (N_IN, 1))
        self.consequents = initial_consequents(rule_base)
        self.input_scale = float(input_scale)
        self.torque_scale = float(torque_scale)

    def arrays(self) -> dict[str, np.ndarray]:
        """The saved arrays by state-dict name (the scales as 0-d arrays), sharing memory."""
        return {"centres": self.centres, "consequents": self.consequents,
                "input_scale": np.array(self.input_scale),
                "torque_scale": np.array(self.torque_scale)}

    def predict_np(self, dM: np.ndarray) -> np.ndarray:
        """Recommended P_dr (2,) N·m for one ΔM (2,) N·m."""
        c, p = self.centres, self.consequents
        s_in, s_out = self.input_scale, self.torque_scale
        y, _ = eval_rules(dM[0] / s_in, dM[1] / s_in, c[0].tolist(), c[1].tolist(), p)
        return s_out * np.asarray(y)
