"""ZMP from the sole sensors (Sect. 3.3, Fig. 3a). Pure numpy.

Sensors F1..F4 as in :meth:`RobotParams.sole_sensor_positions`: 1, 2 at the heel (x = −l1),
3, 4 at the toe (x = +l2); 1, 3 at y = −l3/2, 2, 4 at y = +l3/2 (x forward, y left, z up).

Sign convention (a decision, the printed formula is inconsistent with this layout). The
paper prints ΔM_y = l2[(F3+F4) − (F3⁰+F4⁰)] − l1[(F1+F2) − (F1⁰+F2⁰)] = Σ x_i ΔF_i and then
Δx = −ΔM_y/F_r, which would put the ZMP behind when the toes are loaded more. We keep every
moment a TRUE moment of the vertical reactions about the axes through 0_zmp, r × F:

    ΔM_x =  Σ y_i ΔF_i = l3/2 [(F2+F4) − (F2⁰+F4⁰)] − l3/2 [(F1+F3) − (F1⁰+F3⁰)]   (as printed)
    ΔM_y = −Σ x_i ΔF_i = −{ l2 [(F3+F4) − (F3⁰+F4⁰)] − l1 [(F1+F2) − (F1⁰+F2⁰)] }  (sign flipped)
    F_r = Σ F_i,   Δx = −ΔM_y / F_r,   Δy = ΔM_x / F_r                               (as printed)

so Δx = Σ x_i ΔF_i / F_r points forward when the toes take more load. Δx, Δy equal the COP
displacement exactly when F_r = F_r⁰ (or the nominal COP is at the origin); otherwise they
are the paper's moment-deviation estimate.
"""

from __future__ import annotations

import warnings

import numpy as np

_EPS_F = 1e-9  # N: below this total normal force there is no ZMP


def zmp_deviation(
    F: np.ndarray, F0: np.ndarray, l1: float, l2: float, l3: float
) -> tuple[float, float, float, float, float]:
    """Sect. 3.3: (ΔM_x N·m, ΔM_y N·m, F_r N, Δx m, Δy m) of one sole.

    F, F0: (4,) measured and nominal sensor forces F1..F4, N. Δx, Δy are nan when F_r ≤ 0.
    See the module docstring for the sign of ΔM_y.
    """
    F = np.asarray(F, dtype=float)
    dF = F - np.asarray(F0, dtype=float)  # (4,)
    h = 0.5 * l3
    dMx = h * (dF[1] + dF[3]) - h * (dF[0] + dF[2])
    dMy = -(l2 * (dF[2] + dF[3]) - l1 * (dF[0] + dF[1]))
    Fr = float(F.sum())
    if Fr <= _EPS_F:
        return float(dMx), float(dMy), Fr, float("nan"), float("nan")
    return float(dMx), float(dMy), Fr, float(-dMy / Fr), float(dMx / Fr)


def zmp_world(
    corner_points: np.ndarray, f_normal: np.ndarray, normal: np.ndarray | None = None
) -> np.ndarray:
    """(2,) absolute ZMP of both feet together, world (x, y) in m; nan when nothing is loaded.

    corner_points: (2, 4, 3) world positions of the sole corners (the sensor points), m;
    f_normal: (2, 4) their normal forces, N (0 for a foot in the air, so this is the one-foot
    ZMP in SSP and the common ZMP in DSP).

    The pads push along the ground normal n and their tangential forces act in the ground
    plane, so the point of the plane about which the reactions have no in-plane moment is the
    normal-force-weighted mean of the contact points. With ``normal`` (the ground normal,
    plane through the origin) the corners are first projected onto the plane along n; the
    result is the world (x, y) of that point of the plane, the same vertical projection used
    for the support polygon (:mod:`bipedrl.balance.polygon`). Without it the corners are used
    as given (flat ground: the sub-mm pad penetration does not change x, y).
    """
    P = np.asarray(corner_points, dtype=float).reshape(-1, 3)  # (8, 3)
    w = np.asarray(f_normal, dtype=float).reshape(-1)  # (8,)
    if normal is not None:
        n = np.asarray(normal, dtype=float)
        n = n / np.linalg.norm(n)
        P = P - np.outer(P @ n, n)
    s = w.sum()
    if s <= _EPS_F:
        return np.full(2, np.nan)
    return (w @ P[:, :2]) / s


def zmp_batch(F: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(n, 2) ZMP of n samples of both feet: the normal-force-weighted mean of the corners,
    world x, y, m; nan where nothing is loaded. F (n, 8) normal forces, N; P (n, 8, 2) corner
    x, y, m. The vectorised form of :func:`zmp_world` (without the projection), for whole
    batches of recorded rows."""
    Fz = F.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        zmp = np.einsum("nc,nck->nk", F, P) / Fz[:, None]
    zmp[Fz <= 0.0] = np.nan
    return zmp


def corner_forces_from_wrench(
    Fz: float, Mx: float, My: float, sensor_xy: np.ndarray, clip: bool = True
) -> np.ndarray:
    """(4,) corner forces of a rigid sole on 4 equal linear springs carrying (F_z, M_x, M_y).

    Moments are true moments about the sole-frame x, y axes through its origin:
    M_x = Σ y_i F_i, M_y = −Σ x_i F_i. The planar deflection of a rigid sole gives
    F_i = k(δ0 + θ_x y_i − θ_y x_i), i.e. F in the row space of A = [1; y; −x] (3×4), which
    is the minimum-norm solution F = Aᵀ(AAᵀ)⁻¹ [F_z, M_x, M_y]. Used for the nominal F_i⁰.

    When a corner would pull (COP outside the support of the positive solution) a
    RuntimeWarning is issued; with ``clip`` the pulling corners are dropped (lifted) and the
    rest re-solved in the least-squares sense, so the result is ≥ 0 (and exact while the COP
    stays inside the triangle of the remaining corners).
    """
    xy = np.asarray(sensor_xy, dtype=float)[:, :2]  # (4, 2)
    A = np.vstack([np.ones(len(xy)), xy[:, 1], -xy[:, 0]])  # (3, 4)
    b = np.array([Fz, Mx, My], dtype=float)
    F = np.linalg.lstsq(A, b, rcond=None)[0]  # minimum norm
    if np.all(F >= -1e-9 * max(abs(Fz), 1.0)):
        return np.maximum(F, 0.0)
    warnings.warn(
        f"corner_forces_from_wrench: a corner would pull (F = {np.round(F, 3)} N); "
        + ("lifting it" if clip else "returned unclipped"),
        RuntimeWarning,
        stacklevel=2,
    )
    if not clip:
        return F
    active = F > 0.0
    for _ in range(len(F)):
        Fa = np.linalg.lstsq(A[:, active], b, rcond=None)[0]
        if np.all(Fa >= 0.0):
            break
        idx = np.flatnonzero(active)
        active[idx[Fa < 0.0]] = False
    out = np.zeros(len(F))
    out[active] = np.maximum(Fa, 0.0)
    return out
