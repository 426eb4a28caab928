"""Each leg's force compliance (compiled): the leg yields to the normal force its sole carries
beyond the plan's share, like a damper in series with its pad (``leg_damper``).

The pads are stiff (≈ 5·10⁵ N/m a sole) and P1 tracks positions at ω_n = 20 rad/s: a foot
landing at the plan's 0.05 m/s stopped against the body's whole mass (a ≈ 300 N strike), the
weight it took in the first 10 ms of double support did not follow the plan's transfer, and
the body's vertical mode on the pads (≈ 27 Hz in double support) rang for ≈ 150 ms after every
touch-down: 83 % of the double-support |ZMP − p_d|² of the flat walk was made in the first
50 ms after a touch-down. Here each leg i (held or swinging) lengthens at

    Δż_i = −(F_i − w_i F̄) / c − Δz_i / τ_leak,

F_i the sensed normal force of sole i (the sum of its four sensors), F̄ the summed force of
both soles low-passed with ``leg_damper_tau``, w_i = F_i^0 / (F_L^0 + F_R^0) the plan's share
of foot i at this sample, c = ``leg_damper`` (N·s/m) and τ_leak = ``leg_damper_leak``. A landing
foot then gives way at the speed that keeps its force near c times its landing speed less
than what the plan asks of it; in double support the feet's forces follow the plan's
weight transfer; the summed force's fast part (the vertical mode) meets a damper c.

The yield Δz_i is put on q_ref as the leg's change for its pelvis target raised by Δz_i
(``dq_dz``: ∂q_leg/∂z by a forward difference of the analytic leg IK, h = 10 µm), on q̇_ref
with Δż_i and on q̈_ref with Δz̈_i (the difference of Δż_i low-passed with
``swing_qdd_filter``): P1 (computed torque) takes the acceleration at once, where the rate
alone would act through Kv = 40 s⁻¹, slower than the mode.

The numpy form is ``tests/reference_kernels.NumpyFootholdQRef._leg_yield``.
"""

from __future__ import annotations

from bipedrl.jit import kernel

YIELD_SIZE = 7
"""Floats of the yield's state: F̄, then Δz, Δż, Δz̈ of [left, right]."""


@kernel
def leg_yield(F, F0, ys, st, first):  # pragma: no cover - compiled
    """One step of the legs' yield (module docstring) on ``ys`` (:data:`YIELD_SIZE`,): F (2, 4)
    the sole sensors, N; F0 (2,) the plan's load of each foot at this sample, N; ``st`` the
    settings record; ``first``: the first step of an episode (F̄ starts at the sensed sum,
    Δz̈ at 0)."""
    f0 = ((F[0, 0] + F[0, 1]) + F[0, 2]) + F[0, 3]
    f1 = ((F[1, 0] + F[1, 1]) + F[1, 2]) + F[1, 3]
    fs = f0 + f1
    if first:
        ys[0] = fs
    ys[0] += st.b_yield * (fs - ys[0])
    den = max(F0[0] + F0[1], 1e-9)
    for i in range(2):
        fi = f0 if i == 0 else f1
        v = -(fi - (F0[i] / den) * ys[0]) / st.leg_damper - ys[1 + i] / st.yield_leak
        a = 0.0 if first else (v - ys[3 + i]) / st.dt
        ys[5 + i] += st.qdd_beta * (a - ys[5 + i])
        ys[3 + i] = v
        ys[1 + i] += st.dt * v


__all__ = ["YIELD_SIZE", "leg_yield"]
