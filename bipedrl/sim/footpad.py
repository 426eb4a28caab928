"""The paper's elastic footpad (Sect. 3.1, Fig. 1b, eq. 2) as a pure, vectorised force law.

Per sole, four corner units (the sensors F1..F4 of Fig. 3a) and, at the same corners,
horizontal units in the walking and lateral directions. No PyBullet here: the plant reads
the corner positions/velocities, calls :func:`pad_forces` every step and applies the
returned world forces with ``applyExternalForce``.

Vertical unit (per corner, along the ground normal n = R_gw[:, 2]), penetration δ = −n·p::

    F_n = max(0, F_s(δ) + (c0 + λ·δ)·δ̇ + k_m·e)                          (never pulling)
    F_s(δ) = k·δ / (1 − min(δ, 0.9 t)/t)   (stiffening; the line 10 k·δ past 0.9 t)
    ė = δ̇ − e/τ,  τ = c_m/k_m           (Maxwell arm, integrated exactly over dt)

* ``k·δ/(1−δ/t)`` is the linear spring of Fig. 1b that stiffens as the thickness t is
  used up ("the nonlinear vertical springs prevent the elastic pad from being squeezed
  more than is its thickness"); the tangent stiffness grows as (1 − δ/t)⁻²
  (×100 at 0.9 t); past 0.9 t the law becomes the line 10 k·δ, a guard for a discrete step
  that overshoots: δ = t is reached only at 10·k·t = 25 kN per corner (130 m·g on one foot).
* ``λ·δ·δ̇`` is the Hunt–Crossley damper of [20] (no force jump at touch-down).
* ``c0·δ̇`` is a small linear damper and ``k_m·e`` a Maxwell arm (spring k_m in series with
  a damper c_m): together with k this is the standard linear solid (Zener) model of rubber.
  The Maxwell arm is the answer to the damping problem of issue 3: at the slow rocking
  frequencies of the whole robot (3–17 rad/s, ωτ ≪ 1) it is a damper c_m, at the fast mode
  of the light foot (≈ 600–1000 rad/s, ωτ ≫ 1) a spring k_m that adds almost no damping. A
  plain damper large enough to damp the robot (≈ 4000 N·s/m per corner) would make the
  explicit 1 ms step of a 0.007 kg·m² foot unstable (c·dt/I ≫ 2).

Horizontal unit (per corner, ground-frame tangent plane): spring k_t to the anchor a where
the corner touched down plus a damper d_t; the total is capped by Coulomb friction μ·F_n.
On slip the anchor is moved so that the spring force alone equals the capped force
(stick–slip with re-anchoring), so a sliding corner never stores more than μ·F_n/k_t.

Ground level per corner: each corner unit may see its own plane, the ground plane offset by a
level ℓ along its normal (a height step under a footstep, :mod:`bipedrl.sim.ground`): then
δ = ℓ − n·p, and the same law holds on every level. ℓ = 0 everywhere is the one plane.

Shapes: ``(2, 4, ...)`` = (foot: 0 left, 1 right — the caller's order; corner: the sensor
order 1..4 of :meth:`RobotParams.sole_sensor_positions`). Everything SI.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bipedrl.jit import kernel, leaf_kernel
from bipedrl.sim.ground import Block, corner_levels

_FLIP = np.array([1.0, 1.0, -1.0])
_KNEE = 0.9  # fraction of the thickness where the rational spring law is continued linearly


@dataclass
class FootpadParams:
    """Pad parameters, per corner unit. Defaults chosen for the 78.66 kg robot of Table 1.

    Design numbers (robot m = 78.66 kg, COM h ≈ 1.14 m above the sole, m·g·h = 880 N·m;
    corners at x = −0.08 / +0.17 m, y = ±0.06 m; light foot 1.15 kg + 1.53 kg ankle; dt = 1 ms
    explicit, forces evaluated at the start of the step):

    * one foot is statically stable: roll stiffness 4·k·(l3/2)² = 1800 N·m/rad > m·g·h =
      880 N·m/rad (margin ×2.05 with the linear k; ×2.37 with the stiffening at the static
      one-foot load, δ = 1.43 mm); pitch 7810 N·m/rad (×8.9);
    * explicit 1 ms step of the light foot (tests/test_footpad.py, a free 2.68 kg body with the
      foot's effective inertia about its joints, roll 0.007 / pitch 0.036 / yaw 0.04 kg·m²):
      kicks decay under 1 to 10 robot weights. Limitation: a body pitching about its own COM
      with less than ≈ 0.02 kg·m² (the bare foot link, 0.0054) chatters at ≥ 3.6 m·g;
    * damping of the rocking modes: the 78.66 kg rigid body on one foot, COM 1.14 m up,
      measured ζ = 11 % (roll, 0.5 Hz) and 16 % (pitch); the 20 kg block ζ ≈ 16–17 %
      (issue 3's set: 1.5 %). A 2 cm drop of the block dissipates without energy gain.
    """

    k: float = 1.25e5
    """Vertical linear spring per corner, N/m. Static deflection 1.4 mm on one foot, 0.8 mm
    standing; k = 5e4 was too soft for one foot (720 < 880 N·m/rad), ≥ 2e5 chattered."""
    lam: float = 5e4
    """Hunt–Crossley damping λ per corner, N·s/m² (F_d = λ·δ·δ̇): 70 N·s/m at the one-foot
    static deflection, 220 N·s/m at a 3.6 m·g impact."""
    c0: float = 100.0
    """Linear vertical damper per corner, N·s/m (still never pulling: F_n is clipped at 0).
    Kept small: it acts at full strength on the light foot's fast modes."""
    k_m: float = 1.2e5
    """Maxwell-arm spring per corner, N/m (high-frequency stiffening of the rubber)."""
    tau_m: float = 0.05
    """Maxwell-arm relaxation time τ = c_m/k_m, s (c_m = 6000 N·s/m per corner: the rocking
    damper; ωτ ≤ 0.8 at the rocking modes, ≥ 30 at the foot modes)."""
    thickness: float = 0.02
    """Pad thickness t, m (a rubber sole); the spring stiffens as δ → t, so 10 m·g on one
    foot compresses it by 8.7 mm only."""
    k_t: float = 5e4
    """Horizontal spring per corner (walking and lateral directions), N/m: 0.17 mm per corner
    under the 67 N shear of a 5° slope."""
    d_t: float = 100.0
    """Horizontal damper per corner, N·s/m (ζ ≈ 5 % for the whole robot sliding on 8 units;
    larger values eat the foot's explicit-step budget through the 0.16 m lever to the ankle)."""
    mu: float = 0.8
    """Coulomb friction coefficient, rubber on a dry floor, dimensionless."""

    def __post_init__(self) -> None:
        for name in ("k", "k_m", "tau_m", "thickness", "k_t"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{type(self).__name__}.{name} must be > 0, "
                                 f"got {getattr(self, name)}")
        for name in ("lam", "c0", "d_t", "mu"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{type(self).__name__}.{name} must be >= 0, "
                                 f"got {getattr(self, name)}")


def _zeros(*shape: int, dtype: type = float) -> np.ndarray:
    return np.zeros(shape, dtype=dtype)


@dataclass
class PadState:
    """Per-corner memory of both pads; ``PadState()`` is the state with no contact.

    Its arrays are views of two (:attr:`floats`, :attr:`flags`), which the compiled law
    takes (:func:`_pad_views`: two arrays to unbox a step instead of five)."""

    floats: np.ndarray = field(default_factory=lambda: _zeros(32))
    """(32,) anchor, e_m, delta end to end."""
    flags: np.ndarray = field(default_factory=lambda: _zeros(16, dtype=bool))
    """(16,) stuck, in_contact end to end."""

    def __post_init__(self) -> None:
        f, b = self.floats, self.flags
        self.anchor = f[0:16].reshape(2, 4, 2)
        """(2, 4, 2) tangential anchor of each corner in ground-frame (x, y), m."""
        self.e_m = f[16:24].reshape(2, 4)
        """(2, 4) elongation of the Maxwell spring, m (force k_m·e_m; 0 out of contact)."""
        self.delta = f[24:32].reshape(2, 4)
        """(2, 4) pad deflection δ at the last call, m (0 out of contact)."""
        self.stuck = b[0:8].reshape(2, 4)
        """(2, 4) in contact and sticking (the spring–damper force is below μ·F_n)."""
        self.in_contact = b[8:16].reshape(2, 4)
        """(2, 4) penetration δ > 0 at the last call."""


@kernel
def _pad_views(floats, flags):  # pragma: no cover - compiled
    """(e_m, anchor, stuck, in_contact, delta) of a :class:`PadState` from its two arrays."""
    return (floats[16:24].reshape((2, 4)), floats[0:16].reshape((2, 4, 2)),
            flags[0:8].reshape((2, 4)), flags[8:16].reshape((2, 4)),
            floats[24:32].reshape((2, 4)))


def spring_energy(params: FootpadParams, delta: np.ndarray) -> np.ndarray:
    """Energy in the vertical spring, J: ∫₀^δ F_s = k·t²·(−ln(1 − δ/t) − δ/t) up to 0.9 t,
    plus 5 k·(δ² − (0.9 t)²) beyond."""
    t, k = params.thickness, params.k
    d = np.maximum(delta, 0.0)
    dc = _KNEE * t
    dr = np.minimum(d, dc)
    s = dr / t
    u = k * t * t * (-np.log1p(-s) - s)
    return u + (0.5 * k / (1.0 - _KNEE)) * (d * d - dr * dr)


def pad_forces(
    p: np.ndarray,
    v: np.ndarray,
    R_gw: np.ndarray,
    params: FootpadParams,
    st: PadState,
    dt: float = 1e-3,
    level: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Forces of the elastic pads on the 8 sole corners.

    p, v: (2, 4, 3) world positions / velocities of the sole corners, m and m/s. R_gw: (3, 3)
    rotation ground → world; the ground plane passes through the world origin and its normal
    is R_gw[:, 2]. dt: the step the forces will be held for, s (integrates the Maxwell arm).
    level: (2, 4) the ground level ℓ each corner sees, m along the normal (None: 0, the plane).
    Returns (f_world (2, 4, 3) force on each corner in the world frame, N; f_normal (2, 4)
    the vertical-unit forces = sensors F1..F4 of each sole, N). Updates ``st`` in place.
    Per corner (the module docstring gives the law): the vertical unit is the stiffening
    spring + Hunt–Crossley + linear damper + Maxwell arm, never pulling; the horizontal units
    a spring to the corner's anchor (where it touched down) + damper, capped by Coulomb
    friction, the anchor moved while it slips.

    Computed by :func:`_pad_kernel`, a plain loop over the 8 corners compiled with Numba:
    with 8 elements numpy's per-call overhead dominates (measured: numpy form 36 µs, the loop
    in Python floats 16 µs, compiled 9 µs with the call and its arrays;
    ``tests/test_footpad.py`` checks it against the numpy form in
    ``tests/reference_kernels.py`` to 1e-12).
    """
    lev = np.zeros((2, 4)) if level is None else np.ascontiguousarray(level, np.float64)
    return pad_step(np.ascontiguousarray(p, dtype=np.float64).reshape(2, 4, 3),
                    np.ascontiguousarray(v, dtype=np.float64).reshape(2, 4, 3),
                    np.ascontiguousarray(R_gw, dtype=np.float64), kernel_params(params, dt), st,
                    lev.reshape(2, 4))


def pad_step(p: np.ndarray, v: np.ndarray, R_gw: np.ndarray, prm: tuple[float, ...],
             st: PadState, level: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pad_forces` with the parameters already packed (:func:`kernel_params`) and the
    arrays already contiguous float64 and shaped: p, v (2, 4, 3), ``level`` (2, 4) (the
    plant's per-step call; a reshape is 0.2 µs). The pad state ``st`` is updated in place;
    the forces are new arrays (they go into the State)."""
    f, fn = np.empty((2, 4, 3)), np.empty((2, 4))
    _pad_kernel(p, v, R_gw, prm, level, st.floats, st.flags, f, fn)
    return f, fn


def kernel_params(P: FootpadParams, dt: float) -> tuple[float, ...]:
    """The parameters of :func:`_pad_kernel` as a tuple (t, k, λ, c0, k_m, τ_m, k_t, d_t, μ, dt)."""
    return (P.thickness, P.k, P.lam, P.c0, P.k_m, P.tau_m, P.k_t, P.d_t, P.mu, float(dt))


@leaf_kernel
def _pad_kernel(p, v, R, prm, lev, floats, flags, f, fn):  # pragma: no cover - compiled
    """The per-corner law of :func:`pad_forces` as a loop (its numpy form:
    ``tests/reference_kernels.py::pad_forces_vectorised``).

    p, v (2, 4, 3) world corner positions/velocities; R (3, 3) R_gw; prm = (t, k, λ, c0, k_m,
    τ_m, k_t, d_t, μ, dt); lev (2, 4) the ground level of each corner, m (0.0 − x is exactly
    −x: on the plane the law is unchanged to the last bit). The pad state e_m, anchor,
    stuck, in_contact, delta (2, 4, ...) (views of a :class:`PadState`'s ``floats`` and
    ``flags``, :func:`_pad_views`) is updated in place (each corner reads its own
    previous e_m, anchor and contact before writing them); f (2, 4, 3), f_n (2, 4) are
    written whole. In place rather than returned: a kernel's returned array costs ≈ 0.4 µs
    to box (seven of them were 2.7 µs a step against 0.7 µs written into).
    """
    e_m, anc, delta = floats[16:24].reshape((2, 4)), floats[0:16].reshape((2, 4, 2)), \
        floats[24:32].reshape((2, 4))  # (:func:`_pad_views`, here: a leaf kernel calls none)
    stuck, contact = flags[0:8].reshape((2, 4)), flags[8:16].reshape((2, 4))
    t, kk, lam, c0, km, tau_m, kt, dt_, mu, dt = prm
    knee = _KNEE * t
    a = math.exp(-dt / tau_m)
    b = tau_m * (1.0 - a)
    for i in range(8):
        s, c = i // 4, i % 4
        was, e_old = contact[s, c], e_m[s, c]
        px, py, pz = p[s, c, 0], p[s, c, 1], p[s, c, 2]
        vx, vy, vz = v[s, c, 0], v[s, c, 1], v[s, c, 2]
        x = px * R[0, 0] + py * R[1, 0] + pz * R[2, 0]  # ground-frame tangential position
        y = px * R[0, 1] + py * R[1, 1] + pz * R[2, 1]
        pen = lev[s, c] - (px * R[0, 2] + py * R[1, 2] + pz * R[2, 2])  # δ = ℓ − n·p
        gx = vx * R[0, 0] + vy * R[1, 0] + vz * R[2, 0]
        gy = vx * R[0, 1] + vy * R[1, 1] + vz * R[2, 1]
        dd = -(vx * R[0, 2] + vy * R[1, 2] + vz * R[2, 2])  # δ̇
        if pen <= 0.0:
            anc[s, c, 0] = x  # out of contact: the anchor follows (touch-down anchors here)
            anc[s, c, 1] = y
            e_m[s, c] = delta[s, c] = fn[s, c] = 0.0
            stuck[s, c] = contact[s, c] = False
            f[s, c, 0] = f[s, c, 1] = f[s, c, 2] = 0.0
            continue
        contact[s, c] = True
        delta[s, c] = pen
        fs = kk * pen / (1.0 - min(pen, knee) / t)
        e = e_old * a + b * dd
        e_m[s, c] = e
        fs += (lam * pen + c0) * dd + km * e
        n_i = fs if fs > 0.0 else 0.0
        fn[s, c] = n_i
        if was:
            ax, ay = anc[s, c, 0], anc[s, c, 1]
        else:
            ax, ay = x, y
        ftx = kt * (ax - x) - dt_ * gx
        fty = kt * (ay - y) - dt_ * gy
        mag = math.hypot(ftx, fty)
        cap = mu * n_i
        if mag <= cap:
            stuck[s, c] = True
            anc[s, c, 0], anc[s, c, 1] = ax, ay
        else:
            stuck[s, c] = False
            scale = cap / (mag + 1e-12)
            ftx *= scale
            fty *= scale
            anc[s, c, 0], anc[s, c, 1] = x + ftx / kt, y + fty / kt
        f[s, c, 0] = ftx * R[0, 0] + fty * R[0, 1] + n_i * R[0, 2]
        f[s, c, 1] = ftx * R[1, 0] + fty * R[1, 1] + n_i * R[1, 2]
        f[s, c, 2] = ftx * R[2, 0] + fty * R[2, 1] + n_i * R[2, 2]


def pad_energy(p: np.ndarray, R_gw: np.ndarray, params: FootpadParams, st: PadState,
               level: np.ndarray | None = None) -> float:
    """Elastic energy stored in both pads, J: vertical springs, Maxwell springs and the
    horizontal springs to their anchors (for corners in contact per ``st``; ``level`` (2, 4)
    the corners' ground levels, m, None: the plane)."""
    pg = np.asarray(p).reshape(8, 3) @ R_gw
    c = st.in_contact.reshape(8)
    lev = 0.0 if level is None else np.asarray(level, float).reshape(8)
    u = spring_energy(params, lev - pg[:, 2]) * c
    um = 0.5 * params.k_m * st.e_m.reshape(8) ** 2
    r = (pg[:, :2] - st.anchor.reshape(8, 2)) * c[:, None]
    ut = 0.5 * params.k_t * np.sum(r * r, axis=1)
    return float(np.sum(u + um + ut))


def static_deflection(params: FootpadParams, load_N: float, n_corners: int = 4) -> float:
    """Deflection δ, m, of a flat sole whose ``n_corners`` share ``load_N`` (N) equally.

    Solves k·δ/(1 − δ/t) = F (F = load/n): δ = F / (k + F/t) on the stiffening branch.
    """
    f = load_N / n_corners
    if f <= 0.0:
        return 0.0
    t, k = params.thickness, params.k
    d = f / (k + f / t)
    return float(d if d <= _KNEE * t else f * (1.0 - _KNEE) / k)


def tangent_stiffness(params: FootpadParams, delta: float) -> float:
    """dF_s/dδ at δ, N/m: k/(1 − δ/t)² on the stiffening branch, 10 k past 0.9 t."""
    t = params.thickness
    if delta > _KNEE * t:
        return float(params.k / (1.0 - _KNEE))
    d = max(delta, 0.0)
    return float(params.k / (1.0 - d / t) ** 2)


def rocking_stiffness(
    params: FootpadParams, sensor_positions: np.ndarray, load_N: float = 0.0
) -> tuple[float, float]:
    """Static tipping stiffness of one sole, (K_x, K_y) in N·m/rad about x and y.

    Rotation of a rigid sole about the centroid of its corner springs (the vertical load
    unchanged): K_x = Σ k_i (y_i − ȳ)², K_y = Σ k_i (x_i − x̄)². k_i is the linear k
    (``load_N`` = 0) or the tangent stiffness at the static deflection under ``load_N``.
    A foot is statically stable under a COM at height h when K > m·g·h.
    """
    xy = np.asarray(sensor_positions, dtype=float)[:, :2]  # (4, 2)
    n = xy.shape[0]
    kk = tangent_stiffness(params, static_deflection(params, load_N, n)) if load_N > 0 else params.k
    r = xy - xy.mean(axis=0)
    return float(kk * np.sum(r[:, 1] ** 2)), float(kk * np.sum(r[:, 0] ** 2))


CONTACT_KINDS = ("footpad", "rigid")


@dataclass
class ContactConfig(FootpadParams):
    """Foot–ground contact of the plant (``contact``): the pad's parameters (inherited from
    :class:`FootpadParams`, one docstring each) and how the plant uses them."""

    kind: str = "rigid"
    """``footpad``: the paper's elastic pad computed by bipedrl (Fig. 1b); ``rigid``: PyBullet's own
    contact on sole corner spheres."""
    sensor_noise: float = 0.0
    """Standard deviation of Gaussian noise on each sole sensor F1..F4, N (0 = off)."""
    sensor_bias: float = 0.0
    """Offset added to each sole sensor's reading, N (0 = off; readings stay ≥ 0)."""

    def validate(self) -> None:
        if self.kind not in CONTACT_KINDS:
            raise ValueError(f"ContactConfig.kind={self.kind!r} is not valid; choose one of: "
                             f"{', '.join(CONTACT_KINDS)}")
        if not self.mu > 0:
            raise ValueError(f"ContactConfig.mu must be > 0, got {self.mu}")
        if not self.sensor_noise >= 0:
            raise ValueError(f"ContactConfig.sensor_noise must be >= 0 N, got {self.sensor_noise}")


class Pad:
    """The two elastic footpads (:mod:`bipedrl.sim.footpad`) with their per-corner memory, on
    the ground plane and, where given, a :class:`~bipedrl.sim.ground.Block` under one
    footstep (each corner's ground level follows :func:`~bipedrl.sim.ground.corner_levels`)."""

    def __init__(self, params: FootpadParams, dt: float, R_gw: np.ndarray | None = None,
                 block: Block | None = None):
        self.params = params
        self._prm = kernel_params(self.params, dt)
        self.state = PadState()
        self.dt = dt
        self.R_gw = R_gw
        self.block = block
        self.level = np.zeros((2, 4))
        """(2, 4) ground level each corner sees, m along the normal (0: the plane)."""
        self._delta = np.zeros((2, 4))

    def reset(self, p: np.ndarray | None = None) -> None:
        """No contact memory; with a block, each corner's level is the ground's height under
        its position ``p`` (2, 4, 3), world (a start is placed, not stepped onto)."""
        self.state = PadState()
        self.level = np.zeros((2, 4))
        if self.block is not None and p is not None:
            assert self.R_gw is not None, "Pad needs the ground rotation R_gw"
            g = p.reshape(-1, 3) @ self.R_gw
            self.level = self.block.height_at(g[:, 0], g[:, 1]).reshape(2, 4)

    def forces(self, p: np.ndarray, v: np.ndarray, R_gw: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """(f_world (2, 4, 3), f_normal (2, 4)) at corner positions/velocities p, v (world);
        ``R_gw`` defaults to the ground given at construction."""
        R = self.R_gw if R_gw is None else R_gw
        assert R is not None, "Pad needs the ground rotation R_gw"
        if self.block is not None:
            self.level = corner_levels(self.block, self.level, p, R)
        f, fn = pad_step(p, v, R, self._prm, self.state, self.level)  # = pad_forces
        self._delta = self.state.delta
        return f, fn

    def static_deflection(self, total_load: float, n_corners: int = 8) -> float:
        """Deflection when ``n_corners`` share ``total_load`` N equally, m."""
        return static_deflection(self.params, total_load, n_corners)

    def mean_deflection(self) -> float:
        """Mean deflection of the corners in contact at the last call, m (nan if none)."""
        d = self._delta[self._delta > 0]
        return float(d.mean()) if d.size else float("nan")
