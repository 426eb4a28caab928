"""Small dense linear algebra for the compiled per-step kernels (Numba, :mod:`bipedrl.jit`)."""

from __future__ import annotations

import math

import numpy as np

from bipedrl.jit import inline_kernel, kernel


@kernel
def cholesky_solve(S, b):  # pragma: no cover - compiled
    """x (n,) with S x = b for a symmetric positive definite S (n, n), of which only the upper
    triangle S[j, i], j ≤ i, is read: Cholesky S = L Lᵀ, then L y = b and Lᵀ x = y.
    (``np.linalg.solve`` on these 6×6 and 24×24 systems costs more in call overhead than the
    solve itself.)"""
    n = b.shape[0]
    x = np.empty(n)
    cholesky_solve_into(S, b, np.zeros((n, n)), x)
    return x


@inline_kernel
def cholesky_solve_into(S, b, L, x):  # pragma: no cover - compiled
    """:func:`cholesky_solve` into ``x`` (n,), with ``L`` (n, n) its work array (zeroed
    here): for a kernel that makes no array (:func:`~bipedrl.jit.leaf_kernel`)."""
    n = b.shape[0]
    L[:, :] = 0.0
    for i in range(n):
        for j in range(i + 1):
            acc = S[j, i]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = math.sqrt(acc) if i == j else acc / L[j, j]
    for i in range(n):  # L y = b
        acc = b[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
