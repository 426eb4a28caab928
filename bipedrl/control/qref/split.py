"""q_ref's double support at the force level: the desired ZMP split over both feet, and each
foot's normal force tracked by the foot force difference control (Kajita et al. 2010; the
structure of lipm_walking_controller's stabilizer: DCM feedback → desired net wrench →
distribution over the feet → foot admittance).

**The split** (:func:`split_wrench`, the closed form of the distribution QP for the normal
forces and the CoPs): each foot's desired CoP c_i is the one the ankle CoP loop aims at
(:func:`~.cop.cop_target`, inside the sole by ``cop_margin``); the left foot's share α of the
measured total normal force F is the point of the segment c_R → c_L nearest the desired ZMP
p_d, bounded so that each foot keeps at least ``touchdown_force``:

    α = clip((p_d − c_R)·(c_L − c_R) / |c_L − c_R|², f_min / F, 1 − f_min / F),
    F_L,d = α F,  F_R,d = (1 − α) F,  ZMP of the split = α c_L + (1 − α) c_R

(the forces sum to F, the split's ZMP is p_d whenever p_d lies between the two CoPs, and each
CoP is inside its sole).

**The force difference control** (:func:`force_difference`): the held feet are moved apart
along their ground normals by Δz (left down by Δz / 2, right up by Δz / 2) so that the measured
difference F_L − F_R follows F_L,d − F_R,d:

    Δż = k_dfz ((F_L,d − F_R,d) − (F_L − F_R)) − Δz / tau_dfz,   |Δz| ≤ dfz_max

in measured double support; elsewhere Δz leaks with ``tau_dfz_swing``. On the pads (≈ 5·10⁵ N/m
a foot) the loop's time constant is ≈ 1 / (k_dfz · 5·10⁵) s. ``k_dfz = 0`` switches it off (the
split is still computed, for the record)."""

from __future__ import annotations

from bipedrl.jit import kernel


@kernel
def split_wrench(c, p_d, F, f_min, F_d):  # pragma: no cover - compiled
    """The split (module docstring) into ``F_d`` (2,) N: ``c`` (2, 2) [foot, x / y] the feet's
    desired CoPs, m; ``p_d`` (2,) the desired ZMP, m; ``F`` the total normal force, N (> 0);
    ``f_min`` the least force a foot keeps, N. Returns α, the left foot's share."""
    ux, uy = c[0, 0] - c[1, 0], c[0, 1] - c[1, 1]
    d2 = ux * ux + uy * uy
    a = 0.5
    if d2 > 1e-12:
        a = ((p_d[0] - c[1, 0]) * ux + (p_d[1] - c[1, 1]) * uy) / d2
    lo = min(f_min / F, 0.5)
    a = min(max(a, lo), 1.0 - lo)
    F_d[0] = a * F
    F_d[1] = (1.0 - a) * F
    return a


@kernel
def force_difference(F_d, F_meas, dsp, st, mem):  # pragma: no cover - compiled
    """One step of the force difference control (module docstring) on ``mem.dfz`` (2,) m, the
    held feet's displacements along their normals, in place: ``F_d`` (2,) desired and
    ``F_meas`` (2,) measured normal forces, N; ``dsp``: measured double support."""
    dz = mem.dfz[1] - mem.dfz[0]  # the left foot is lowered by Δz / 2, the right raised
    if dsp:
        e = (F_d[0] - F_d[1]) - (F_meas[0] - F_meas[1])
        dz += st.dt * (st.k_dfz * e - dz / st.tau_dfz)
    else:
        dz -= st.dt * dz / st.tau_dfz_swing
    dz = min(max(dz, -st.dfz_max), st.dfz_max)
    mem.dfz[0] = -0.5 * dz
    mem.dfz[1] = 0.5 * dz


__all__ = ["force_difference", "split_wrench"]
