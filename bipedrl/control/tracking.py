"""P1: the computed-torque trajectory-tracking controller of eq. 3 (Sect. 4.1).

Eq. 3 as printed:

    P̂1 = Ĥ [q̈0 + Kv (q̇ − q̇0) + Kp (q − q0)] + ĥ − Ĵᵀ F.

SIGN DECISION. With Ĥ = H, ĥ = h and the true F, eq. 2 and eq. 3 give the error
dynamics ë = ± Kv ė ± Kp e (e = q − q0); with the printed + signs the poles of
s² − k_v s − k_p are unstable for every k_p, k_v > 0, which contradicts the
characteristic polynomial f(s) = s² + k_v s + k_p the paper itself states. We
therefore use the stable law

    q̈_cmd = q̈0 − Kv (q̇ − q̇0) − Kp (q − q0),

i.e. ë + Kv ė + Kp e = 0.

FORM (floating base, measured forces of THIS control step). The paper's model (2)
takes the supporting foot as the base and depends on the foot motion x_cf on the
elastic pad. We use the pelvis as a free-flyer base, so x_cf is carried by the 6
base coordinates, and F = the corner forces f_c measured in this step (world
frame, at the corners). Partition the model M v̇ + h = S P + Jᵀ f into base (b, 6
rows) and joints (j, 18 rows):

    M_bb a_b = (Jᵀ f)_b − h_b − M_bj q̈_cmd          (the base is unactuated)
    P1       = M_jb a_b + M_jj q̈_cmd + h_j − (Jᵀ f)_j

So P1 is the torque that gives the joints q̈_cmd given the body's actual external
forces. Why this form (measured on the elastic pad, issue 5):
* treating the support foot as fixed (a_b from the sole constraint) diverged
  within 10 ms: the ankle torque then acts on the whole body's inertia (~92 kg·m²)
  while the real foot on the pad has ~0.017 kg·m²;
* using forces one step old made the standing robot fall within 3 s.
Pure joint tracking has no balance feedback; that is the compensator's job (P2).

MODEL ERROR (``observer_tau`` > 0, issue 13). The model's equation of motion, with the torques
applied in step k and the velocity change measured over it, leaves a residual

    r = Ĵᵀ F − ĥ + S τ − Ĥ (v_{k+1} − v_k) / dt      (24,: base rows and joint rows)

which is ≈ 0 when the model is the plant (measured on the flat walk: below 3·10⁻⁴ standing,
transients up to 6 N on the base rows at the landings) and is the generalized force the model
is missing otherwise (a trunk 20 % heavy in the model: −86 N on the base's vertical row in
its local frame, −1.1 N·m on the waist pitch).
Low-passed with ``observer_tau`` into d̂, it is added to ĥ in eq. 3 (ĥ + d̂; a disturbance
observer on the generalized forces). With ``observer_rows="weight"`` only the base's vertical
row is observed (d̂ = 0 on the others): a link's mass error is first of all a weight the model
misses, which shows there (−86 N for the trunk 20 % heavy, against −1.1 N·m on the waist),
while a push on the trunk is a horizontal force and moments, which that row does not see
(measured, README: the pushed walks of ``hybrid`` stand with it, and the trunk 20 % heavy; the
legs 20 % heavy fall with it and stand without).
It reads the applied torques from :meth:`applied` (the saturated sum the plant received; P1's
own torques when nobody calls it) and needs the measured base and joint velocities (here the
simulator's; a real robot would differentiate its IMU and encoders, noisier).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bipedrl.jit import kernel, leaf_kernel
from bipedrl.model.dynamics import N_BASE, NV, OFF_H, OFF_J, OFF_ROT, OFF_W, RobotModel
from bipedrl.model.linalg import cholesky_solve_into
from bipedrl.robot.joints import LEG_SLICES
from bipedrl.state import Reference, State

OBSERVER_ROWS = ("all", "weight")
"""What the model-error observer observes: every row of the generalized force, or the weight
(the base's vertical row, :data:`BASE_VERTICAL`)."""
BASE_VERTICAL = 2
"""The base's vertical force row of the generalized force (the z of its linear part)."""


class ComputedTorque:
    """P1 of eq. 3 with Ĥ, ĥ, Ĵ from ``model`` and the measured corner forces.

    ``kp`` (18,) s⁻², ``kv`` (18,) s⁻¹: diagonals of Kp, Kv (URDF order), see
    :func:`bipedrl.control.gains.joint_gains`. With ``update_model=False`` the
    caller calls ``model.update(state)`` once per step itself (when several terms
    share the model).
    """

    def __init__(self, model: RobotModel, kp: np.ndarray, kv: np.ndarray,
                 update_model: bool = True, observer_tau: float = 0.0, dt: float = 1e-3,
                 swing: tuple[float, float] | None = None, swing_force: float = 20.0,
                 observer_rows: str = "all"):
        self.model = model
        self._gains = np.empty((2, 18))  # Kp, Kv: the kernel's one array for them
        self.kp, self.kv = self._gains  # (views)
        self.kp[:] = np.broadcast_to(np.asarray(kp, dtype=float), (18,))
        self.kv[:] = np.broadcast_to(np.asarray(kv, dtype=float), (18,))
        if np.any(self.kp <= 0.0) or np.any(self.kv <= 0.0):
            raise ValueError("Kp and Kv must be positive (f(s) = s² + kv s + kp stable)")
        self.update_model = update_model
        # the swing leg's poles (k_p, k_v) while its sole carries < swing_force (None: the legs')
        self.swing = None if swing is None else (float(swing[0]), float(swing[1]))
        self.swing_force = float(swing_force)
        self._kp0, self._kv0 = self.kp.copy(), self.kv.copy()
        if observer_tau < 0.0 or not dt > 0.0:
            raise ValueError(f"observer_tau must be >= 0 (0 = off) and dt > 0, got "
                             f"{observer_tau}, {dt}")
        self.observer_tau = float(observer_tau)
        if observer_rows not in OBSERVER_ROWS:
            raise ValueError(f"observer_rows must be one of {OBSERVER_ROWS}, got {observer_rows!r}")
        self.dt = float(dt)
        n = model.M.shape[0]
        self.d_hat = np.zeros(n)  # (24,) the observer's generalized force d̂, N / N·m
        # the rows it observes: all, or the base's vertical force (its local z axis, the
        # pelvis upright; Pinocchio's free-flyer velocity is [v; ω] in the base frame)
        self._rows = np.ones(n, dtype=np.bool_)
        if observer_rows == "weight":
            self._rows[:] = False
            self._rows[BASE_VERTICAL] = True
        self._h = np.zeros(n)  # ĥ + d̂ of this step
        self._work = np.zeros(P1_WORK)  # what the kernel writes besides P1 (p1_views)
        work = p1_views(self._work)
        self._Jtf = work.Jtf  # (24,) Ĵᵀ F of this step
        self._M_prev = np.zeros((n, n))
        self._rhs_prev = np.zeros(n)  # Ĵᵀ F − ĥ of the previous step
        self._v_prev = np.zeros(n)
        self._tau_applied = np.zeros(18)
        self._has_prev = False
        self.qdd_cmd = work.qdd  # (18,) last commanded joint acceleration, rad/s²
        self.a_base = work.a_b  # (6,) last predicted base acceleration (local)
        # views into the model's preallocated M (24, 24) and h (24,), updated in place
        b, M, h = N_BASE, model.M, model.h
        self._M_bb, self._M_bj, self._M_jb, self._M_jj = M[:b, :b], M[:b, b:], M[b:, :b], M[b:, b:]
        self._h_b, self._h_j = h[:b], h[b:]

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        """P1 (18,) N·m, URDF order (compiled: :func:`_p1_kernel`; the same law in numpy is
        ``tests/reference_kernels.p1_torques``)."""
        m = self.model
        if self.update_model:
            m.update(state)
        if self.observer_tau > 0.0:
            if self._has_prev:  # d̂ row by row
                _observe(self._M_prev, self._rhs_prev, self._tau_applied, self._v_prev, m.v_pin,
                         self.dt, min(1.0, self.dt / self.observer_tau), self._rows, self.d_hat)
            np.add(m.h, self.d_hat, out=self._h)
            h = self._h
        else:
            h = m.h
        if self.swing is not None:
            self._swing_gains(state)
        tau = np.empty(18)  # new each step (the hybrid sum keeps it as P1's part)
        _p1_kernel(m.arrays, h, state.corner_forces, state.q, state.dq, ref.q0, ref.dq0,
                   ref.ddq0, self._gains, self._work, tau)
        if self.observer_tau > 0.0:  # this step's model, for the residual of the next
            np.copyto(self._M_prev, m.M)
            np.subtract(self._Jtf, m.h, out=self._rhs_prev)
            np.copyto(self._v_prev, m.v_pin)
            np.copyto(self._tau_applied, tau)
            self._has_prev = True
        return tau

    def _swing_gains(self, state: State) -> None:
        """Kp, Kv of this step: each leg whose sole carries < ``swing_force`` takes the swing
        poles, the others the configured ones."""
        assert self.swing is not None
        kp, kv = self.swing
        fz = state.foot_normal_force()
        for i, legs in enumerate(LEG_SLICES):
            if fz[i] < self.swing_force:
                self.kp[legs], self.kv[legs] = kp, kv
            else:
                self.kp[legs], self.kv[legs] = self._kp0[legs], self._kv0[legs]

    def applied(self, tau: np.ndarray) -> None:
        """The torques (18,) the plant received this step (P1 + P2 + P3, saturated): the
        observer's S τ (only it reads them)."""
        if self.observer_tau > 0.0:
            np.copyto(self._tau_applied, tau)

    def reset_episode(self) -> None:
        """A new episode: the observer starts from d̂ = 0."""
        self.d_hat[:] = 0.0
        self._has_prev = False


class P1Work(NamedTuple):
    """What :func:`_p1_kernel` writes besides P1: views of one (48,) array (:func:`p1_views`)."""

    Jtf: np.ndarray  # (24,) Ĵᵀ F, N / N·m
    qdd: np.ndarray  # (18,) q̈_cmd, rad/s²
    a_b: np.ndarray  # (6,) the base's acceleration (local)


P1_WORK = 24 + 18 + 6 + 12 + 6 + 36 + 6
"""Floats of :func:`_p1_kernel`'s work array: :class:`P1Work`'s fields, then its scratch
(the feet's corner forces in foot axes (12,), the base rows' right-hand side (6,), the
Cholesky factor (6, 6) and the solution (6,))."""


@kernel
def p1_views(work):  # pragma: no cover - compiled
    """:class:`P1Work` as views of ``work`` (:data:`P1_WORK`,)."""
    return P1Work(work[0:24], work[24:42], work[42:48])


@leaf_kernel
def _p1_kernel(arrays, h, cf, q, dq, q0, dq0, ddq0, gains, work,
               tau):  # pragma: no cover - compiled
    """P1 (18,) into ``tau``, q̈_cmd (18,), a_b (6,) of eq. 3 (the numpy form:
    ``tests/reference_kernels.p1_torques``) and Ĵᵀ F into ``work`` (:func:`p1_views`).
    (Written into, not returned: each returned array costs ≈ 0.4 µs to box.)

    ``arrays`` the model's (:func:`~bipedrl.model.dynamics.model_views`: M (24, 24), JL
    (2, 6, 24) foot Jacobians (LOCAL), Rf (2, 3, 3) foot rotations, W (6, 12) corner forces ->
    foot wrench), h (24,) ĥ (with the observer's d̂); cf (2, 4, 3) measured corner forces,
    world; ``gains`` (2, 18) Kp, Kv. M_bb a_b = rhs is solved by Cholesky (M_bb is symmetric
    positive definite). (Three arrays for the model's, one for the gains and one for what is
    written: ≈ 0.1 µs a step for each array argument less; a leaf kernel: the views of
    :func:`~bipedrl.model.dynamics.model_views` and :func:`p1_views` made here, the scratch in
    ``work``.)
    """
    M = arrays[0:OFF_H].reshape((NV, NV))
    Rf = arrays[OFF_ROT:OFF_J].reshape((2, 3, 3))
    JL = arrays[OFF_J:OFF_W].reshape((2, 6, NV))
    W = arrays[OFF_W:OFF_W + 72].reshape((6, 12))
    Jtf, qdd, a_b = work[0:24], work[24:42], work[42:48]
    fl, rhs, L, x = work[48:60], work[60:66], work[66:102].reshape((6, 6)), work[102:108]
    kp, kv = gains[0], gains[1]
    nj = q.shape[0]
    nb = M.shape[0] - nj
    for i in range(nj):
        qdd[i] = ddq0[i] - kv[i] * (dq[i] - dq0[i]) - kp[i] * (q[i] - q0[i])
    # Ĵᵀ F = Σ_feet J_footᵀ W Rᵀ f (the foot wrench from the corner forces in foot axes)
    Jtf[:] = 0.0
    for s in range(2):
        for c in range(4):
            for a in range(3):
                fl[3 * c + a] = Rf[s, 0, a] * cf[s, c, 0] + Rf[s, 1, a] * cf[s, c, 1] \
                    + Rf[s, 2, a] * cf[s, c, 2]
        for r in range(6):
            w = 0.0
            for k in range(12):
                w += W[r, k] * fl[k]
            for i in range(M.shape[0]):
                Jtf[i] += w * JL[s, r, i]
    # base rows: M_bb a_b = Jtf_b − h_b − M_bj q̈
    for r in range(nb):
        acc = Jtf[r] - h[r]
        for i in range(nj):
            acc -= M[r, nb + i] * qdd[i]
        rhs[r] = acc
    cholesky_solve_into(M[:nb, :nb], rhs, L, x)  # M_bb symmetric (its upper triangle read)
    for r in range(nb):
        a_b[r] = x[r]
    # joint rows: P1 = M_jb a_b + M_jj q̈ + h_j − Jtf_j
    for r in range(nj):
        acc = h[nb + r] - Jtf[nb + r]
        for k in range(nb):
            acc += M[nb + r, k] * a_b[k]
        for k in range(nj):
            acc += M[nb + r, nb + k] * qdd[k]
        tau[r] = acc


@kernel
def _observe(M, rhs, tau, v_prev, v, dt, alpha, rows, d):  # pragma: no cover
    """d += alpha (r − d) in place, r = rhs + S τ − M (v − v_prev) / dt (module docstring), on
    the rows where ``rows`` (24,) is true (the others are left as they are: 0)."""
    n = M.shape[0]
    nb = n - tau.shape[0]
    dv = np.empty(n)
    for j in range(n):
        dv[j] = v[j] - v_prev[j]
    for i in range(n):
        if not rows[i]:
            continue
        r = rhs[i] + (tau[i - nb] if i >= nb else 0.0)
        for j in range(n):
            r -= M[i, j] * dv[j] / dt
        d[i] += alpha * (r - d[i])


def saturate(tau: np.ndarray, limits: np.ndarray | float) -> tuple[np.ndarray, int]:
    """Clip torques (18,) to ±limits (N·m, scalar or (18,)); return (tau, n_saturated)."""
    lim = np.asarray(limits, dtype=float)
    if np.any(lim <= 0.0):
        raise ValueError("torque limits must be positive, N·m")
    n = int(np.count_nonzero(np.abs(tau) > lim))
    return np.clip(tau, -lim, lim), n
