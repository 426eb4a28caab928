"""Settings of q_ref (:mod:`bipedrl.control.qref`): the config dataclass, and the record the
compiled step reads them from by name (:func:`kernel_settings`). Units SI."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bipedrl.gait.clock import PhaseClockConfig


@dataclass
class CaptureConfig:
    """The capture step (``controller.stabilizer.capture.*``; issue 27, the next footstep
    adapted): in single support the swing foot's landing target is moved by the part of the
    measured DCM error ξ − ξ_0 that the support ankle cannot hold, grown to the nominal
    touch-down as the linear inverted pendulum grows it, ξ_td − ξ_0,td ≈ Δp + (ξ − ξ_0 − Δp)
    e^{ω T} (T the time to the nominal touch-down, Δp the CoP offset the ankle holds,
    ``ankle_reach``). The foot then lands under the DCM the plan expects there; the footholds
    (the held feet's offset from their planned places) carry the pelvis, the COM, ξ_0 and
    0_zmp of the next steps to the moved foot. Lengths in m, times in s."""

    on: bool = False
    """Move the swing foot's landing target by the capture step (off: the plan's place).
    Measured on (``hybrid``, seed 0, ``gain`` 0.25, ``freeze`` 0.85): 14 of the 16 pushes of
    issue 27 item 4 (20 N·s sagittal, 10 N·s lateral, both signs, phases 0–0.75 of the flat
    walk's step 3) stand against 12 without it (every sagittal push stands but −x at phases 0
    and 0.5); ``flat_walk`` and ``slope_walk`` are byte-identical with it on (their DCM error
    never leaves ``ankle_reach``); ``robust_slopes`` keeps 105 of 105."""
    gain: float = 0.25
    """Share of the grown DCM error the landing is moved by, 1. Measured on the 16 pushes
    (``hybrid``; 12 stand without the capture step): with ``freeze`` 0.85, 0.25 stands 14 and
    0.5 13; with ``freeze`` 0.7, 0.25 stands 12 (other cells), 0.5 11 and 1.0 7."""
    ankle_reach: list[float] = field(default_factory=lambda: [0.03, 0.02])
    """[x, y] DCM error (ground frame of the support sole) the support ankle holds by its CoP
    alone: only the error beyond it moves the foot, m."""
    max_dx: float = 0.1
    """Bound on the landing's move along the support sole's x (step length), m."""
    max_dy: float = 0.1
    """Bound on the landing's move along the support sole's y (step width), m."""
    min_width: float = 0.14
    """The moved landing keeps at least this lateral distance from the support sole's origin
    (no leg crossing; a plan narrower than it is kept as planned), m."""
    speed: float = 0.5
    """The landing's move follows its aim at most this fast, m/s (then low-passed by ``tau``:
    a 0.1 m jump through the 30 ms low-pass alone swung the leg at 3 m/s and lifted the support
    foot off)."""
    tau: float = 0.03
    """Low-pass of the landing's move, s (the DCM error jumps under a push)."""
    freeze: float = 0.85
    """The move's aim is held from this share of the nominal swing on, 1 (the foot then lands
    without a horizontal velocity of its own). Measured on the 16 pushes with ``gain`` 0.25:
    0.7 stands 12 (a push at phase 0.75, in mid-swing, has not moved the landing by then),
    0.8 and 0.85 stand 14, 0.95 12 (the late moves fall at 10–12 s)."""

    def __post_init__(self) -> None:
        if len(self.ankle_reach) != 2:
            raise ValueError(f"CaptureConfig.ankle_reach must have 2 values [x, y], got "
                             f"{self.ankle_reach}")
        if not self.tau > 0:
            raise ValueError(f"CaptureConfig.tau must be > 0, got {self.tau}")


@dataclass
class QRefConfig:
    """Settings of q_ref (``controller.stabilizer.*``): the sensed contacts, the controller's
    pad estimate, the footholds, the swing targets and the ankle CoP/DCM loop. Units SI."""

    com_height: float = 1.07
    """z_c of the linear inverted pendulum (ω = √(g/z_c)), m."""
    touchdown_force: float = 50.0
    """Sole-normal force above which a foot is taken as landed, N."""
    liftoff_force: float = 20.0
    """Sole-normal force below which a foot is taken as lifted, N."""
    debounce: int = 3
    """Control steps a force must stay beyond its threshold to change the contact, 1."""
    descent_speed: float = 0.1
    """A swing foot still in the air after its nominal swing descends along the ground normal
    at this speed, m/s."""
    pad_k: float = 1.25e5
    """The controller's estimate of the pad's vertical spring per corner, N/m."""
    pad_thickness: float = 0.02
    """The controller's estimate of the pad thickness, m."""
    k_cop: list[float] = field(default_factory=lambda: [1.0, 8.0])
    """Ankle CoP control gains [x → ankle pitch, y → ankle roll], rad/(m·s) (0 = off). The
    pad turns ≈ 10 m of CoP per rad of foot pitch and ≈ 2.3 m per rad of roll: both loops
    then settle in ≈ 50 ms, slower than P1 (ω_n = 20 rad/s)."""
    k_dcm_single: float = 2.0
    """DCM feedback gain on the desired CoP in single support, 1."""
    k_dcm_double: float = 2.0
    """DCM feedback gain on the desired CoP of each foot in double support, 1."""
    cop_margin: float = 0.015
    """The desired CoP is clipped this far inside the sole's sensor rectangle, m."""
    ankle_max: float = 0.1
    """Bound on each ankle correction, rad."""
    tau_ankle: float = 2.0
    """Leak of the ankle correction of a loaded foot, s."""
    tau_ankle_swing: float = 0.1
    """Leak of the ankle correction of an unloaded foot, s."""
    tau_foothold: float = 0.05
    """Low-pass of the foothold offset that shifts the nominal motion, s."""
    tau_sole: float = 0.02
    """Low-pass of the measured support sole the swing path is placed on, s."""
    tau_start: float = 0.8
    """Time constant with which the start pose blends into the nominal pelvis pose, s."""
    swing_pelvis_tau: float = 0.05
    """The swing leg hangs from the pelvis target moved by the low-passed pelvis position error
    (measured − target, this time constant, s; 0 = the pelvis target alone): the slow error
    (the body ≈ 2 mm off its target) put the swing foot that much off its aim — 26–44 ms early
    landings on the 3° downhill — while the measured position itself fed the pads' vertical
    mode back. Frozen while a late foot descends (a body sinking toward a pit drove the foot
    down faster than ``descent_speed``: 3.5 kN at the 2 cm pit). With it (and the walk's
    0.05 m/s touch-down) the hybrid 10-step walk stands on 30 of 45 slope cells × seeds
    (the ``robust_slopes`` sweep, |γ1| ≤ 3°, |γ2| ≤ 2°, seeds 0–2), against 19 without."""
    qd_filter: float = 0.002
    """Low-pass of d/dt (q_ref − q0) in q̇_ref, s (10 ms: the flat walk had 33 / 20 mm of ZMP
    error against 19 / 12 mm)."""
    swing_qdd: bool = True
    """Feed the swing leg's q̈ of its modification forward: q̈_ref = q̈0 + d/dt of the
    (low-passed) d/dt (q_ref − q0) on the leg whose foot is in the air, ``swing_qdd_settle``
    after its lift-off and outside a late descent (else q̈0 alone). On a slope the swing path in
    the support sole's frame is the flat plan's turned by the slope, and P1 at ω_n tracks a
    missing acceleration a with an error a / ω_n² (the sole ran 0.4 → 1.4 mm below its aim and
    the 3° downhill feet landed 26–44 ms early). Measured (hybrid 10-step walks): the slope
    cells |γ1| ≤ 3°, |γ2| ≤ 2° × seeds 0–2 walk 45 of 45 against 30 without, every
    touch-down within −10 … +4 ms of the plan; the flat walk's ZMP error 12.6 / 7.7 mm against
    18.3 / 10.7."""
    swing_qdd_filter: float = 0.002
    """Low-pass of that second derivative, s (5 ms: 44 of 45 cells, the flat walk's landing
    peak twice as high; 10–20 ms: the walks fell, the lag)."""
    swing_qdd_settle: float = 0.03
    """Time after a lift-off before the swing leg's q̈ feed-forward starts, s (the references
    jump at the held / swing switch)."""
    reland_load: float = 100.0
    """A foot that lost its sensed contact after it landed, while the plan has it in double
    support with a nominal load above this (N) and not unloading, descends along the ground
    normal at ``descent_speed`` until it lands again, as a late foot does (a foot that has not
    touched down keeps descending until it feels force: lipm_walking_controller). 0 = off: it
    is aimed at the ground surface like a swing foot and carries nothing — the closing step's
    foot then tapped at ≈ 50 N while the body toppled toward it (12.9 s: the walk pushed with
    10 N·s at mid-step, the 5 and 10 kg payloads). Measured with 100 N (hybrid 10-step walks):
    those walks stand; the slope sweep keeps 86 of 105 (the same 19 walks fall), the flat walk
    is unchanged to the bit."""
    liftoff_swing: float = 0.0
    """A foot in sensed contact whose nominal swing has begun lifts off (debounced) once its
    normal force is below this, N (0 = off: ``liftoff_force`` alone). A trailing foot that kept
    30–50 N on its heel past its nominal lift-off stayed held at its foothold and never swung
    (the frozen zero rule base on the slope walk, 3.70 s). Off in ``hybrid``: with 50 N its
    slope sweep walks 85 of 105 (86 without) and the pushed walks meet issue 13's target, but
    the 10 kg payload walk stands on 1 of 3 seeds (3 of 3 without); on in the learning
    experiments (``slope_learn``, ``slope_walk_learn``)."""
    cop_with_p2: bool = False
    """Keep the own CoP loop in single support beside an absorbed P2 (P2 then adds to it)."""
    p2_damping: list[float] = field(default_factory=lambda: [190.0, 48.0])
    """[ankle pitch, ankle roll] damping with which q_ref takes P2's ankle torques as rates of
    the ankle references, Δθ̇ = P̂2 / damping, N·m·s/rad: the PI baseline's kp = 0.5 then gives
    the same loop as ``k_cop`` (0.5 · m·g / 190 ≈ 2 rad/(m·s), 0.5 · m·g / 48 ≈ 8)."""
    p3_stiffness: float = 5.0e4
    """P3 (the impact PI, eq. 11–14) through q_ref: its corrective force F_c on the landing
    foot becomes a displacement of that foot's held target, −F_c / this stiffness along the
    ground normal, N/m (> 0)."""
    zmp_to_p2: bool = True
    """P2 regulates the ZMP to the desired p_d (with the DCM feedback) instead of 0_zmp."""
    reach_ratio: float = 0.0
    """The pelvis lowered for the ground the latched feet measure (:mod:`.reach`): by the least
    constant δ that keeps every leg of the plan, placed on that plane, within this fraction of
    L1 + L2 (hip pitch to ankle pitch axis), 1 (0 = off; the flat plan's legs reach 0.976). On
    flat ground δ = 0. Measured on ``robust_slopes`` under ``hybrid`` (105 walks, 86 stand
    off): 0.9825 stands 105; 0.98 103 (the (−5°, 3°) seeds 0 and 1 fell), 0.985 104
    ((5°, −3°) seed 2 fell at 8.81 s), 0.99 let (3°, 3°) seed 0 fall at 12.27 s: a narrow
    optimum, the walks at the grid's corners are marginal. ``slope_walk`` 29.4 / 19.8 →
    25.1 / 16.8 mm of ZMP error. On in ``hybrid`` (0.9825)."""
    reach_ramp: float = 1.0
    """Time over which the pelvis moves to a new δ (a smoothstep, from the start or from the
    touch-down that measured a new plane), s."""
    leg_damper: float = 0.0
    """Each leg yields to the normal force its sole carries beyond the plan's share of the
    (low-passed) summed force, like a damper of this constant in series with its pad,
    N·s/m (0 = off; :mod:`.compliance`). Measured under ``hybrid`` (seed 0), ZMP error RMS
    x / y of ``flat_walk`` and ``slope_walk``: off 12.6 / 7.7 and 16.2 / 11.2 mm; 2500
    (on in ``hybrid``) 5.6 / 2.3 and 8.1 / 3.6 mm, 11 touch-downs a walk as off; 2000 5.2 / 2.3
    and 8.4 / 3.7 mm with 19 touch-downs on flat ground (the closing step's foot, which the
    plan leaves unloaded, lands, unloads and lands again); 3000 6.2 / 2.5 and 8.4 / 3.8;
    4000 9.3 / 4.0 and 12.2 / 4.7; 1000 and 1500 9.0 / 4.4 and 13.6 / 9.0 mm (flat, 27 and
    19 touch-downs); 8000 9.9 / 3.8 mm (flat)."""
    leg_damper_tau: float = 0.05
    """Low-pass of the summed sole force whose plan's share each foot is to carry, s.
    Measured (``hybrid``, seed 0; ZMP error RMS of ``flat_walk`` and ``slope_walk``, and
    their double-support |ZMP − p_d| RMS): 0.05 5.6 / 2.3 and 8.2 / 3.6 mm, 17.0 and 22.9 mm;
    0.02 8.3 / 3.2 and 9.0 / 4.0 mm, 20.7 and 24.2; 0.15 8.6 / 3.9 and 10.7 / 4.7 mm, 20.7
    and 24.4 (15 touch-downs on flat ground, 11 at 0.05)."""
    leg_damper_leak: float = 0.3
    """Leak of each leg's yield back to the plan, s. Measured as ``leg_damper_tau``: 0.3
    (above); 0.1 9.0 / 3.9 and 8.5 / 3.9 mm, 20.6 and 24.9; 1.0 5.9 / 2.5 and 10.9 / 5.1 mm,
    18.2 and 26.5 (13 touch-downs on flat ground). The yield's q̈ is low-passed with
    ``swing_qdd_filter`` (2 ms; 1 ms: 6.5 / 2.4 and 7.2 / 3.3 mm, 18.1 and 20.6)."""
    clock: PhaseClockConfig = field(default_factory=PhaseClockConfig)
    """Phases by contact (:mod:`bipedrl.gait.clock`): the plan's time τ waits for a late
    touch-down or lift-off and gains an early one, within bounds; q_ref and the nominal
    references are read at τ instead of t (off: τ = t)."""

    capture: CaptureConfig = field(default_factory=CaptureConfig)
    """The capture step (:class:`CaptureConfig`): the swing foot's landing moved by the DCM
    error the support ankle cannot hold."""

    def __post_init__(self) -> None:
        for key in ("com_height", "pad_k", "pad_thickness", "tau_ankle", "tau_ankle_swing",
                    "tau_foothold", "tau_sole", "tau_start", "qd_filter", "swing_qdd_filter",
                    "p3_stiffness", "reach_ramp", "leg_damper_tau",
                    "leg_damper_leak"):
            if not getattr(self, key) > 0:
                raise ValueError(f"QRefConfig.{key} must be > 0, got {getattr(self, key)}")
        if not self.liftoff_force < self.touchdown_force:
            raise ValueError("QRefConfig.liftoff_force must be < touchdown_force")
        if self.debounce < 1:
            raise ValueError("QRefConfig.debounce must be >= 1")
        for key in ("leg_damper", "reland_load", "liftoff_swing", "swing_qdd_settle",
                    "swing_pelvis_tau"):
            if not getattr(self, key) >= 0.0:
                raise ValueError(f"QRefConfig.{key} must be >= 0, got {getattr(self, key)}")
        if not (self.reach_ratio == 0.0 or 0.5 <= self.reach_ratio <= 1.0):
            raise ValueError(f"QRefConfig.reach_ratio must be 0 (off) or in [0.5, 1], got "
                             f"{self.reach_ratio}")
        if len(self.k_cop) != 2:
            raise ValueError(f"QRefConfig.k_cop must have 2 gains [x, y], got {self.k_cop}")
        if len(self.p2_damping) != 2:
            raise ValueError(f"QRefConfig.p2_damping must have 2 values, got {self.p2_damping}")


SETTINGS = np.dtype([
    ("dt", np.float64),  # control step, s
    ("omega", np.float64),  # ω = √(g / z_c) of the LIPM, 1/s
    ("tau_foothold", np.float64),
    ("swing_pelvis_tau", np.float64),
    ("pad_k", np.float64),
    ("pad_thickness", np.float64),
    ("ankle_h", np.float64),  # height of the ankle-roll axis above the sole, m
    ("descent_speed", np.float64),
    ("qd_filter", np.float64),
    ("L1", np.float64),  # thigh, m
    ("L2", np.float64),  # shin, m
    ("L3", np.float64),  # ankle link, m
    ("cop_margin", np.float64),
    ("touchdown_force", np.float64),
    ("tau_ankle", np.float64),
    ("tau_ankle_swing", np.float64),
    ("ankle_max", np.float64),
    ("b_sole", np.float64),  # dt / tau_sole
    ("on", np.float64),  # the contact detector's thresholds, N
    ("off", np.float64),
    ("debounce", np.int64),  # control steps
    ("liftoff_swing", np.float64),
    ("reland_load", np.float64),
    ("qdd_beta", np.float64),  # dt / (swing_qdd_filter + dt)
    ("qdd_settle", np.int64),  # swing_qdd_settle in control steps
    ("k_dcm_single", np.float64),
    ("k_dcm_double", np.float64),
    ("k_cop_x", np.float64),
    ("k_cop_y", np.float64),
    ("pelvis_err_on", np.bool_),  # swing_pelvis_tau > 0
    ("swing_qdd", np.bool_),
    ("yield_on", np.bool_),  # leg_damper > 0
    ("leg_damper", np.float64),
    ("b_yield", np.float64),  # dt / leg_damper_tau
    ("yield_leak", np.float64),  # leg_damper_leak, s
    ("cap_on", np.bool_),  # capture.on
    ("cap_gain", np.float64),
    ("cap_reach_x", np.float64),
    ("cap_reach_y", np.float64),
    ("cap_max_dx", np.float64),
    ("cap_max_dy", np.float64),
    ("cap_min_width", np.float64),
    ("cap_beta", np.float64),  # dt / capture.tau
    ("cap_speed", np.float64),
    ("cap_freeze", np.float64),
])
"""The record the compiled step reads q_ref's settings from, by field name."""


def kernel_settings(c: QRefConfig, dt: float, omega: float, ankle_h: float,
                    legs: tuple[float, float, float], contact: tuple[float, float, int]):
    """The settings of ``c`` as a :data:`SETTINGS` record (``legs``: L1, L2, L3 in m;
    ``contact``: the detector's on, off thresholds, N, and its debounce, steps)."""
    r = np.zeros(1, SETTINGS)[0]
    r["dt"], r["omega"], r["tau_foothold"] = dt, omega, c.tau_foothold
    r["swing_pelvis_tau"], r["pad_k"], r["pad_thickness"] = c.swing_pelvis_tau, c.pad_k, \
        c.pad_thickness
    r["ankle_h"], r["descent_speed"], r["qd_filter"] = ankle_h, c.descent_speed, c.qd_filter
    r["L1"], r["L2"], r["L3"] = legs
    r["cop_margin"], r["touchdown_force"] = c.cop_margin, c.touchdown_force
    r["tau_ankle"], r["tau_ankle_swing"], r["ankle_max"] = c.tau_ankle, c.tau_ankle_swing, \
        c.ankle_max
    r["b_sole"] = dt / c.tau_sole
    r["on"], r["off"], r["debounce"] = contact
    r["liftoff_swing"], r["reland_load"] = c.liftoff_swing, c.reland_load
    r["qdd_beta"] = dt / (c.swing_qdd_filter + dt)
    r["qdd_settle"] = int(round(c.swing_qdd_settle / dt))
    r["k_dcm_single"], r["k_dcm_double"] = c.k_dcm_single, c.k_dcm_double
    r["k_cop_x"], r["k_cop_y"] = c.k_cop
    r["pelvis_err_on"], r["swing_qdd"] = c.swing_pelvis_tau > 0.0, c.swing_qdd
    r["yield_on"], r["leg_damper"] = c.leg_damper > 0.0, c.leg_damper
    r["b_yield"], r["yield_leak"] = dt / c.leg_damper_tau, c.leg_damper_leak
    cap = c.capture
    r["cap_on"], r["cap_gain"] = cap.on, cap.gain
    r["cap_reach_x"], r["cap_reach_y"] = cap.ankle_reach
    r["cap_max_dx"], r["cap_max_dy"], r["cap_min_width"] = cap.max_dx, cap.max_dy, cap.min_width
    r["cap_beta"], r["cap_speed"], r["cap_freeze"] = dt / cap.tau, cap.speed, cap.freeze
    return r


__all__ = ["SETTINGS", "CaptureConfig", "QRefConfig", "kernel_settings"]
