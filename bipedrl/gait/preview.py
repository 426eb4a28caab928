"""ZMP preview control on the cart-table model (Kajita et al. 2003).

Cart-table model: the robot is a point mass at constant height ``z_c`` on a
massless table; its ZMP is

    p = x − (z_c / g) ẍ.                                         (cart-table ZMP)

Discretised with the COM jerk ``u`` as input, piecewise constant over ``dt``:

    x_{k+1} = A x_k + B u_k,   p_k = C x_k,   x = [x, ẋ, ẍ]ᵀ,
    A = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]],  B = [dt³/6, dt²/2, dt]ᵀ,
    C = [1, 0, −z_c/g].

The preview servo (Katayama et al. 1985, as used by Kajita 2003) minimises
Σ Q_e e_k² + R Δu_k² with e = p − p_ref, which gives

    u_k = −G_i Σ_{i≤k} e_i − G_x x_k − Σ_{j=1}^{N_L} G_d(j) p_ref(k+j).

Because the jerk is constant over each interval, the resulting COM trajectory is
an exact piecewise cubic (:class:`PiecewiseJerk`), so it can be evaluated at any
time with exactly consistent position, velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY = 9.81  # m/s², the same value as Pinocchio's default model.gravity


def cart_table(dt: float, zc: float, g: float = GRAVITY) -> tuple[np.ndarray, ...]:
    """(A (3,3), B (3,), C (3,)) of the discrete cart-table model."""
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt**3 / 6, dt * dt / 2, dt])
    C = np.array([1.0, 0.0, -zc / g])
    return A, B, C


@dataclass(frozen=True)
class PreviewGains:
    """Gains of the preview servo: integral G_i, state G_x (3,), preview G_d (N_L,)."""

    G_i: float
    G_x: np.ndarray  # (3,)
    G_d: np.ndarray  # (N_L,)
    dt: float  # s
    zc: float  # m


def _dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
          tol: float = 1e-12, max_iter: int = 200_000) -> np.ndarray:
    """Stabilising solution of the discrete algebraic Riccati equation (fixed-point iteration)."""
    P = Q.copy()
    for _ in range(max_iter):
        BtP = B.T @ P  # (1, n)
        K = np.linalg.solve(R + BtP @ B, BtP @ A)  # (1, n)
        P_new = Q + A.T @ P @ A - A.T @ P @ B @ K
        if np.max(np.abs(P_new - P)) <= tol * max(1.0, np.max(np.abs(P_new))):
            return P_new
        P = P_new
    raise RuntimeError("preview control: Riccati iteration did not converge")


def preview_gains(dt: float, zc: float, horizon: float, q_weight: float,
                  r_weight: float, g: float = GRAVITY) -> PreviewGains:
    """Gains of the preview servo for a preview horizon ``horizon`` (s)."""
    A, B, C = cart_table(dt, zc, g)
    # augmented system of the increments: X_k = [e_k, Δx_k]
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = C @ A
    At[1:, 1:] = A
    Bt = np.concatenate([[C @ B], B]).reshape(4, 1)
    Qt = np.zeros((4, 4))
    Qt[0, 0] = q_weight
    R = np.array([[r_weight]])
    P = _dare(At, Bt, Qt, R)
    S = R + Bt.T @ P @ Bt  # (1, 1)
    K = np.linalg.solve(S, Bt.T @ P @ At)  # (1, 4)
    G_i, G_x = float(K[0, 0]), K[0, 1:].copy()
    Ac = At - Bt @ K
    n_l = int(round(horizon / dt))
    G_d = np.empty(n_l)
    G_d[0] = -G_i
    X = -Ac.T @ P @ np.array([1.0, 0.0, 0.0, 0.0])  # (4,)
    for j in range(1, n_l):
        G_d[j] = float(np.linalg.solve(S, Bt.T @ X)[0])
        X = Ac.T @ X
    return PreviewGains(G_i, G_x, G_d, dt, zc)


@dataclass(frozen=True)
class PiecewiseJerk:
    """A trajectory with constant jerk on each interval [k dt, (k+1) dt).

    ``x``, ``v``, ``a`` (n+1, d) at the knots, ``j`` (n, d) jerk per interval;
    beyond the last knot the motion continues with zero jerk.
    """

    dt: float
    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray

    def __call__(self, t: np.ndarray, deriv: int = 0) -> np.ndarray:
        """Position (deriv=0), velocity (1), acceleration (2) at times ``t`` (M,) -> (M, d)."""
        t = np.asarray(t, dtype=float)
        n = self.j.shape[0]
        k = np.clip(np.floor(t / self.dt + 1e-9).astype(int), 0, n)
        tau = (t - k * self.dt)[:, None]
        jk = np.vstack([self.j, np.zeros((1, self.j.shape[1]))])[k]
        x, v, a = self.x[k], self.v[k], self.a[k]
        if deriv == 0:
            return x + v * tau + a * tau**2 / 2 + jk * tau**3 / 6
        if deriv == 1:
            return v + a * tau + jk * tau**2 / 2
        if deriv == 2:
            return a + jk * tau
        raise ValueError(f"deriv must be 0, 1 or 2, got {deriv}")

    def __add__(self, other: PiecewiseJerk) -> PiecewiseJerk:
        assert self.dt == other.dt and self.j.shape == other.j.shape
        return PiecewiseJerk(self.dt, self.x + other.x, self.v + other.v,
                             self.a + other.a, self.j + other.j)

    def shifted(self, offset: np.ndarray) -> PiecewiseJerk:
        """The same motion translated by a constant ``offset`` (d,)."""
        return PiecewiseJerk(self.dt, self.x + offset, self.v, self.a, self.j)


def preview_track(gains: PreviewGains, p_ref: np.ndarray,
                  x0: np.ndarray | None = None) -> PiecewiseJerk:
    """COM trajectory whose cart-table ZMP follows ``p_ref`` (n+1, d) sampled at ``gains.dt``.

    The reference is held at its last value beyond its end (the preview needs
    ``horizon`` seconds of future). ``x0`` (3, d): initial [x, ẋ, ẍ]; default at
    rest at ``p_ref[0]``.
    """
    p_ref = np.asarray(p_ref, dtype=float)
    if p_ref.ndim == 1:
        p_ref = p_ref[:, None]
    n1, d = p_ref.shape
    A, B, C = cart_table(gains.dt, gains.zc)
    n_l = gains.G_d.shape[0]
    padded = np.vstack([p_ref, np.repeat(p_ref[-1:], n_l + 1, axis=0)])  # (n1+n_l+1, d)
    X = np.zeros((n1, 3, d))
    U = np.zeros((n1 - 1, d))
    x = np.zeros((3, d)) if x0 is None else np.array(x0, dtype=float)
    if x0 is None:
        x[0] = p_ref[0]
    # The servo law is the sum of its increment form Δu_k (Katayama): written about the
    # initial state and reference, u_k = −G_i Σe − G_x (x_k − x_init) − Σ G_d (p(k+j) − p_0),
    # so a robot at rest on a constant reference stays at rest.
    x_init, p0 = x.copy(), p_ref[0].copy()
    e_sum = np.zeros(d)
    for k in range(n1):
        X[k] = x
        if k == n1 - 1:
            break
        e_sum += C @ x - p_ref[k]
        u = (-gains.G_i * e_sum - gains.G_x @ (x - x_init)
             - gains.G_d @ (padded[k + 1:k + 1 + n_l] - p0))
        U[k] = u
        x = A @ x + np.outer(B, u)
    return PiecewiseJerk(gains.dt, X[:, 0], X[:, 1], X[:, 2], U)
