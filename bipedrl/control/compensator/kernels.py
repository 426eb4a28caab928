"""Compiled kernels of the GARIC learner's per-step work (Numba, :mod:`bipedrl.jit`).

At a learner tick every control step (the biped's setting, issue 12) the numpy form of a step
costs ≈ 66 µs, most of it call overhead on arrays of 2–25 numbers. These kernels do the same
arithmetic in loops:

* :func:`act` — the ASN: fuzzify ΔM on the two 5-MF partitions, the 4 rules that fire, the
  normalised output y (2,) (:func:`~.anfis.eval_rules`) and, while the SAM explores, the
  accumulation of ∂y/∂p, ∂y/∂c (``tests/reference_kernels.rule_grads``);
* :func:`td_update` — the TD(λ) step of critic and actor at the end of a learner interval
  (eq. 4–7; its numpy form is ``tests/reference_kernels.garic_learn``);
* :func:`aen_value` — the critic's v(x).

``tests/test_kernels.py`` checks each against its numpy form (``tests/reference_kernels.py``;
to 1e-12: the sums are taken in
another order and ``exp`` is libm's rather than numpy's, so the last bit may differ).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from bipedrl.jit import kernel


@kernel
def _fuzzify(u, c):  # pragma: no cover - compiled
    """(k, t, 1/h) of u on the centres c (5,): :func:`~.anfis.fuzzify`."""
    if u <= c[0]:
        return 0, 0.0, 0.0
    if u >= c[4]:
        return 3, 1.0, 0.0
    k = 0
    while u >= c[k + 1]:
        k += 1
    ih = 1.0 / (c[k + 1] - c[k])
    return k, (u - c[k]) * ih, ih


@kernel
def act(ux, uy, c, p, g_p, g_c, accumulate):  # pragma: no cover - compiled
    """Normalised ASN output (y0, y1) for the scaled inputs ux, uy; centres c (2, 5),
    consequents p (2, 5, 5). With ``accumulate``, adds ∂y/∂p to g_p (5, 5) and ∂y/∂c to
    g_c (2, 2, 5) (the SAM's eligibility of this step)."""
    kx, tx, ihx = _fuzzify(ux, c[0])
    ky, ty, ihy = _fuzzify(uy, c[1])
    mx0, mx1 = 1.0 - tx, tx
    my0, my1 = 1.0 - ty, ty
    y = np.empty(2)
    for o in range(2):
        b00, b01 = p[o, kx, ky], p[o, kx, ky + 1]
        b10, b11 = p[o, kx + 1, ky], p[o, kx + 1, ky + 1]
        q0 = my0 * b00 + my1 * b01
        q1 = my0 * b10 + my1 * b11
        y[o] = mx0 * q0 + mx1 * q1
        if accumulate:
            if ihx != 0.0:
                dq = (q0 - q1) * ihx
                g_c[o, 0, kx] += (1.0 - tx) * dq
                g_c[o, 0, kx + 1] += tx * dq
            if ihy != 0.0:
                r0 = mx0 * b00 + mx1 * b10
                r1 = mx0 * b01 + mx1 * b11
                dr = (r0 - r1) * ihy
                g_c[o, 1, ky] += (1.0 - ty) * dr
                g_c[o, 1, ky + 1] += ty * dr
    if accumulate:
        g_p[kx, ky] += mx0 * my0
        g_p[kx, ky + 1] += mx0 * my1
        g_p[kx + 1, ky] += mx1 * my0
        g_p[kx + 1, ky + 1] += mx1 * my1
    return y[0], y[1]


@kernel
def aen_inputs(e, err_scale, clip, R_bar):  # pragma: no cover - compiled
    """The AEN input x (k + 2,) = (clip(e/err_scale, ±clip), R̄, bias 1)."""
    n = e.shape[0]
    x = np.empty(n + 2)
    for i in range(n):
        x[i] = min(max(e[i] / err_scale[i], -clip), clip)
    x[n] = R_bar
    x[n + 1] = 1.0
    return x


@kernel
def _forward(x, A, B, C, y):  # pragma: no cover - compiled
    """v = B·x + C·y with the hidden units y = σ(A x) written into ``y`` (the AEN)."""
    n_h, n_x = A.shape
    v = 0.0
    for j in range(n_x):
        v += B[j] * x[j]
    for i in range(n_h):
        a = 0.0
        for j in range(n_x):
            a += A[i, j] * x[j]
        y[i] = 1.0 / (1.0 + math.exp(-a))
        v += C[i] * y[i]
    return v


@kernel
def aen_value(x, A, B, C):  # pragma: no cover - compiled
    """v = B·x + C·σ(A x) (the AEN; numpy: ``tests/reference_kernels.aen_value``)."""
    return _forward(x, A, B, C, np.empty(A.shape[0]))


class Net(NamedTuple):
    """The learner's arrays :func:`td_update` reads and updates in place."""

    A: np.ndarray  # (n_h, n_x) AEN input → hidden weights
    B: np.ndarray  # (n_x,) AEN input → output weights
    C: np.ndarray  # (n_h,) AEN hidden → output weights
    zA: np.ndarray  # eligibility traces of A, B, C (eq. 5–6)
    zB: np.ndarray
    zC: np.ndarray
    zp: np.ndarray  # (2, 5, 5) actor traces of the consequents
    zc: np.ndarray  # (2, 5) actor traces of the centres
    g_p: np.ndarray  # (5, 5) accumulated ∂μ̄/∂p of the interval
    g_c: np.ndarray  # (2, 2, 5) accumulated ∂μ̄/∂c
    noise: np.ndarray  # (2,) the SAM's exploration noise of the interval
    p: np.ndarray  # (2, 5, 5) rule consequents
    c: np.ndarray  # (2, 5) MF centres


class Rates(NamedTuple):
    """The settings :func:`td_update` reads."""

    gamma: float  # γ, discount
    lam: float  # λ, trace decay
    td_clip: float  # bound on R̂ in the weight steps
    lr_critic: float  # β
    lr_actor: float  # α of the consequents
    lr_antecedent: float  # α of the centres
    p_lim: float  # bound on each consequent (inf: none)
    gap: float  # least gap between neighbouring centres


@kernel
def td_update(x_prev, x, has_next, v_terminal, R_bar, net, explored, n_g,
              rates):  # pragma: no cover - compiled
    """TD(λ) update of the interval that ends now (eq. 4–7), in place on ``net`` (a
    :class:`Net`, settings ``rates`` a :class:`Rates`); returns (R̂, v).

    Critic: R̂ = R̄ + γ v(x) − v(x_prev) (v(x) → ``v_terminal`` without a next state: a fall),
    traces z ← γλ z + ∂v/∂w, weights w += β·clip(R̂)·z. Actor (a stochastic real-valued unit):
    z_θ ← γλ z_θ + n ⊙ ∂μ̄/∂θ, θ −= α·clip(R̂)·z_θ; consequents clamped to ±p_lim (inf: none),
    centres kept ordered with ``gap``."""
    A, B, C, zA, zB, zC = net.A, net.B, net.C, net.zA, net.zB, net.zC
    zp, zc, g_p, g_c, noise, p, c = net.zp, net.zc, net.g_p, net.g_c, net.noise, net.p, net.c
    gamma, lam, td_clip, lr_critic = rates.gamma, rates.lam, rates.td_clip, rates.lr_critic
    lr_actor, lr_antecedent, p_lim, gap = rates.lr_actor, rates.lr_antecedent, rates.p_lim, \
        rates.gap
    n_h, n_x = A.shape
    gl = gamma * lam
    y = np.empty(n_h)
    v_old = _forward(x_prev, A, B, C, y)
    v_next = aen_value(x, A, B, C) if has_next else v_terminal
    R_hat = R_bar + gamma * v_next - v_old  # eq. 4
    R_step = min(max(R_hat, -td_clip), td_clip)  # fall guard (td_clip)
    step = lr_critic * R_step  # eq. 7
    for i in range(n_h):
        g = C[i] * y[i] * (1.0 - y[i])
        for j in range(n_x):
            zA[i, j] = zA[i, j] * gl + g * x_prev[j]
            A[i, j] += step * zA[i, j]
        zC[i] = zC[i] * gl + y[i]
        C[i] += step * zC[i]
    for j in range(n_x):
        zB[j] = zB[j] * gl + x_prev[j]
        B[j] += step * zB[j]
    a_p = lr_actor * R_step
    inv = 1.0 / n_g if (explored and n_g) else 0.0
    n0, n1 = noise[0] * inv, noise[1] * inv
    for a in range(5):
        for b in range(5):
            zp[0, a, b] = zp[0, a, b] * gl + n0 * g_p[a, b]
            zp[1, a, b] = zp[1, a, b] * gl + n1 * g_p[a, b]
            for o in range(2):
                q = p[o, a, b] - a_p * zp[o, a, b]
                p[o, a, b] = min(max(q, -p_lim), p_lim)
    a_c = lr_antecedent * R_step
    for d in range(2):
        for k in range(5):
            zc[d, k] = zc[d, k] * gl + (n0 * g_c[0, d, k] + n1 * g_c[1, d, k])
            if a_c != 0.0:
                c[d, k] -= a_c * zc[d, k]
        if a_c != 0.0:
            for k in range(1, 5):
                c[d, k] = max(c[d, k], c[d, k - 1] + gap)
    v_after = aen_value(x, A, B, C) if has_next else v_next
    return R_hat, v_after
