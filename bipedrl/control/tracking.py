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

from bipedrl.model.dynamics import N_BASE, RobotModel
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
        """P1 (18,) N·m, URDF order."""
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


def saturate(tau: np.ndarray, limits: np.ndarray | float) -> tuple[np.ndarray, int]:
    """Clip torques (18,) to ±limits (N·m, scalar or (18,)); return (tau, n_saturated)."""
    lim = np.asarray(limits, dtype=float)
    if np.any(lim <= 0.0):
        raise ValueError("torque limits must be positive, N·m")
    n = int(np.count_nonzero(np.abs(tau) > lim))
    return np.clip(tau, -lim, lim), n
