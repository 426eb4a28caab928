"""q_ref's ankle CoP loop with DCM feedback (foot damping control, Kajita et al. 2010).

Each loaded foot's ankle pitch and roll references are integrated so that the foot's measured
centre of pressure p goes to its desired one p_d:

    Δθ̇ = k_cop (p_d − p) − Δθ / tau_ankle,    p_d = clip(p_0 + k_dcm (ξ − ξ_0))

(p_0 the nominal CoP from the nominal sensor forces, ξ = c + ċ/ω the measured DCM, ξ_0 the
plan's at the footholds, clipped ``cop_margin`` inside the sole). On the elastic pad the light
foot turns first, so the ankle reference sets the CoP fast; with k_dcm > 1 the divergent
component of the COM decays, at the price of a ZMP error of k_dcm (ξ − ξ_0). Toward the
nominal CoP alone the ankle roll wound up to 65 mrad in one single support and the body fell
sideways. An unloaded foot's correction leaks with ``tau_ankle_swing``.
"""

from __future__ import annotations

from bipedrl.jit import kernel


@kernel
def ankle_cop_loop(F, P, F0, contact, xi, gains, k_dcm, st, ankle):  # pragma: no cover
    """One step of the loop (module docstring) on ``ankle`` (2, 2) [foot, pitch / roll] rad,
    in place: F (2, 4) measured and F0 (2, 4) nominal corner forces, N; P (2, 4, 3) corner
    points, m; ``contact`` (2,); ``xi`` (2,) the DCM error ξ − ξ_0, m; ``gains`` (2,) k_cop,
    rad/(m·s); ``st`` the settings record (:data:`~.settings.SETTINGS`)."""
    margin, f_min, dt = st.cop_margin, st.touchdown_force, st.dt
    tau, tau_swing, ankle_max = st.tau_ankle, st.tau_ankle_swing, st.ankle_max
    sign = (1.0, -1.0)  # x: toe down (pitch +) moves the CoP forward; y: roll + moves it −y
    for i in range(2):
        Fs = F[i, 0] + F[i, 1] + F[i, 2] + F[i, 3]
        if contact[i] and Fs > f_min:
            F0s = F0[i, 0] + F0[i, 1] + F0[i, 2] + F0[i, 3]
            for a in range(2):
                lo, hi, c0, cm = 1e300, -1e300, 0.0, 0.0
                for j in range(4):
                    x = P[i, j, a]
                    lo, hi = min(lo, x), max(hi, x)
                    cm += F[i, j] * x
                    c0 += (F0[i, j] * x) if F0s > 1.0 else 0.25 * x
                if F0s > 1.0:
                    c0 /= F0s
                p_d = min(max(c0 + k_dcm * xi[a], lo + margin), hi - margin)
                e = p_d - cm / Fs
                ankle[i, a] += dt * (gains[a] * e * sign[a] - ankle[i, a] / tau)
        else:
            for a in range(2):
                ankle[i, a] -= dt * ankle[i, a] / tau_swing
        for a in range(2):
            ankle[i, a] = min(max(ankle[i, a], -ankle_max), ankle_max)


__all__ = ["ankle_cop_loop"]
