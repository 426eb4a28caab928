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
"""

from __future__ import annotations

import numpy as np

from bipedrl.jit import kernel
from bipedrl.model.dynamics import N_BASE, RobotModel
from bipedrl.model.linalg import cholesky_solve
from bipedrl.state import Reference, State


class ComputedTorque:
    """P1 of eq. 3 with Ĥ, ĥ, Ĵ from ``model`` and the measured corner forces.

    ``kp`` (18,) s⁻², ``kv`` (18,) s⁻¹: diagonals of Kp, Kv (URDF order), see
    :func:`bipedrl.control.gains.joint_gains`. With ``update_model=False`` the
    caller calls ``model.update(state)`` once per step itself (when several terms
    share the model).
    """

    def __init__(self, model: RobotModel, kp: np.ndarray, kv: np.ndarray,
                 update_model: bool = True):
        self.model = model
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), (18,)).copy()
        self.kv = np.broadcast_to(np.asarray(kv, dtype=float), (18,)).copy()
        if np.any(self.kp <= 0.0) or np.any(self.kv <= 0.0):
            raise ValueError("Kp and Kv must be positive (f(s) = s² + kv s + kp stable)")
        self.update_model = update_model
        self.qdd_cmd = np.zeros(18)  # (18,) last commanded joint acceleration, rad/s²
        self.a_base = np.zeros(N_BASE)  # (6,) last predicted base acceleration (local)
        # views into the model's preallocated M (24, 24) and h (24,), updated in place
        b, M, h = N_BASE, model.M, model.h
        self._M_bb, self._M_bj, self._M_jb, self._M_jj = M[:b, :b], M[:b, b:], M[b:, :b], M[b:, b:]
        self._h_b, self._h_j = h[:b], h[b:]

    def torques(self, state: State, ref: Reference) -> np.ndarray:
        """P1 (18,) N·m, URDF order (compiled: :func:`_p1_kernel`; the same law in numpy is
        :meth:`torques_reference`)."""
        m = self.model
        if self.update_model:
            m.update(state)
        tau, self.qdd_cmd, self.a_base = _p1_kernel(
            m.M, m.h, m.J_feet_local, m.foot_rot, m._W, state.corner_forces, state.q, state.dq,
            ref.q0, ref.dq0, ref.ddq0, self.kp, self.kv)
        return tau

    def torques_reference(self, state: State, ref: Reference) -> np.ndarray:
        """:meth:`torques` in numpy (the readable form; tests check the two agree)."""
        m = self.model
        if self.update_model:
            m.update(state)
        # eq. 3, stable sign (see module docstring): ë + Kv ė + Kp e = 0
        qdd = ref.ddq0 - self.kv * (state.dq - ref.dq0) - self.kp * (state.q - ref.q0)
        Jtf = m.contact_generalized_force(state.corner_forces)  # (24,) Ĵᵀ F, measured now
        b = N_BASE
        rhs = Jtf[:b] - self._h_b - self._M_bj @ qdd  # (6,) N, N·m
        a_b = np.linalg.solve(self._M_bb, rhs)  # (6,) base acceleration, local coordinates
        self.qdd_cmd, self.a_base = qdd, a_b
        return self._M_jb @ a_b + self._M_jj @ qdd + self._h_j - Jtf[b:]


@kernel
def _p1_kernel(M, h, JL, Rf, W, cf, q, dq, q0, dq0, ddq0, kp, kv):  # pragma: no cover - compiled
    """(P1 (18,), q̈_cmd (18,), a_b (6,)) of :meth:`ComputedTorque.torques_reference`.

    M (24, 24), h (24,) model; JL (2, 6, 24) foot Jacobians (LOCAL), Rf (2, 3, 3) foot
    rotations, W (6, 12) corner forces -> foot wrench; cf (2, 4, 3) measured corner forces,
    world. M_bb a_b = rhs is solved by Cholesky (M_bb is symmetric positive definite).
    """
    nj = q.shape[0]
    nb = M.shape[0] - nj
    qdd = np.empty(nj)
    for i in range(nj):
        qdd[i] = ddq0[i] - kv[i] * (dq[i] - dq0[i]) - kp[i] * (q[i] - q0[i])
    # Ĵᵀ F = Σ_feet J_footᵀ W Rᵀ f (the foot wrench from the corner forces in foot axes)
    Jtf = np.zeros(M.shape[0])
    fl = np.empty(12)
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
    rhs = np.empty(nb)
    for r in range(nb):
        acc = Jtf[r] - h[r]
        for i in range(nj):
            acc -= M[r, nb + i] * qdd[i]
        rhs[r] = acc
    a_b = cholesky_solve(M[:nb, :nb], rhs)  # M_bb symmetric (its upper triangle is read)
    # joint rows: P1 = M_jb a_b + M_jj q̈ + h_j − Jtf_j
    tau = np.empty(nj)
    for r in range(nj):
        acc = h[nb + r] - Jtf[nb + r]
        for k in range(nb):
            acc += M[nb + r, k] * a_b[k]
        for k in range(nj):
            acc += M[nb + r, nb + k] * qdd[k]
        tau[r] = acc
    return tau, qdd, a_b


def saturate(tau: np.ndarray, limits: np.ndarray | float) -> tuple[np.ndarray, int]:
    """Clip torques (18,) to ±limits (N·m, scalar or (18,)); return (tau, n_saturated)."""
    lim = np.asarray(limits, dtype=float)
    if np.any(lim <= 0.0):
        raise ValueError("torque limits must be positive, N·m")
    n = int(np.count_nonzero(np.abs(tau) > lim))
    return np.clip(tau, -lim, lim), n
