"""Configuration of the nominal gait (config group ``gait``: ``halfstep``, ``walk``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

KINDS = ("stand", "halfstep", "walk")
HALFSTEP_FOOTSTEPS = 1
"""Footsteps (nominal heel strikes) of the half-step window: its one landing."""
ARMS = ("still", "swing")
SIDES = ("left", "right")


@dataclass
class GaitConfig:
    """Nominal walking pattern on flat ground (Sect. 5: half-step l = 0.40 m, T = 0.75 s)."""

    kind: str = "halfstep"
    """"halfstep": one step window of a steady walk (Fig. 6, 7); "walk": n_steps from
    standing to standing; "stand": hold a standing posture (no ``plan``)."""
    knee_bend: float = 0.0
    """Stand only: knee flexion of the standing posture, rad (hip and ankle compensate)."""
    step_length: float = 0.40
    """l, m: forward distance between the two sole origins at heel strike."""
    step_period: float = 0.75
    """T, s: one step = single support + double support."""
    ds_fraction: float = 0.2
    """Fraction of the step period spent in double support (ZMP transfer), 1."""
    n_steps: int = 10
    """Number of steps of the walk (kind="walk"); the first and last are half steps
    from / to feet side by side, the others are full steps of length l, 1."""
    com_height: float = 1.07
    """z_c, m: COM height of the cart-table model; the pelvis height is chosen so that the
    multibody COM of the standing pose sits at this height. 1.07 m keeps the knees bent
    (>= 0.44 rad, at the trailing leg at heel strike of a 0.40 m step; 1.08 m gives
    0.28 rad, 1.10 m is out of reach)."""
    foot_spacing: float = 0.20
    """Lateral distance between the two sole origins, m."""
    zmp_offset_x: float = 0.045
    """Planned ZMP of a support foot ahead of its sole origin, m (0.045 = centre of the
    sole, whose corners are at x = -0.08 and +0.17)."""
    clearance: float = 0.05
    """Swing-foot apex height above the ground, m."""
    landing_velocity: float = 0.0
    """Downward velocity of the swing foot at touch-down, m/s (sets the impact)."""
    preview_horizon: float = 1.6
    """Preview horizon of the ZMP preview control, s (must cover >= 2 steps)."""
    preview_dt: float = 0.005
    """Sample time of the preview controller, s (the COM is exact piecewise cubic in between)."""
    q_weight: float = 1.0
    """Q_e, weight of the ZMP tracking error in the preview cost, 1/m²."""
    r_weight: float = 1e-6
    """R, weight of the COM jerk increment in the preview cost, s⁶/m²."""
    refine_iterations: int = 4
    """Passes of preview control on the multibody ZMP error (Kajita 2003, second stage)."""
    arms: str = "still"
    """"still" (arms hang, elbows slightly bent) or "swing" (counter-swing to the legs)."""
    arm_swing_amplitude: float = 0.25
    """Shoulder angle per step length of foot separation when arms="swing", rad."""
    elbow_angle: float = -0.2
    """Constant elbow angle, rad (negative = forearm forward)."""
    first_swing: str = "right"
    """Swing foot of the first step of a walk (kind="walk")."""
    halfstep_support: str = "left"
    """Support foot of the half-step window."""
    halfstep_ds_tail: float | None = None
    """s kept after heel strike in the half-step window; None = the whole double support, so
    the window lasts exactly T. Longer than the double support, the window goes on with the
    walk it is cut from (the next single support): a run longer than T sets it from its
    ``duration`` (:func:`gait_for_run`), so that past T the plan is still a motion the body
    can follow (holding its last sample asks a body moving at 0.5 m/s to stop dead)."""
    t_stand: float = 3.2
    """Standing still at the start of a walk, s; at least the preview horizon, so that at
    t = 0 the preview does not yet see the first ZMP transfer and the robot really stands
    still (the COM of a ZMP-following motion starts to move ahead of the ZMP). Twice the
    horizon (default) lets the refinement passes start at rest too (measured: with one
    horizon the passes kick the pelvis at t = 0, an 11 mm ZMP error)."""
    t_start: float = 0.6
    """Initial double support: ZMP transfer from between the feet to the first support foot, s."""
    t_stop: float = 0.6
    """Final double support: ZMP transfer back between the feet, s."""
    t_settle: float = 1.5
    """Standing after the final transfer so the COM comes to rest, s."""
    dt: float = 0.001
    """Sample time of the nominal trajectories, s."""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"gait.kind={self.kind!r}: valid values are {KINDS}")
        if self.arms not in ARMS:
            raise ValueError(f"gait.arms={self.arms!r}: valid values are {ARMS}")
        if self.first_swing not in SIDES:
            raise ValueError(f"gait.first_swing={self.first_swing!r}: valid {SIDES}")
        if self.halfstep_support not in SIDES:
            raise ValueError(f"gait.halfstep_support={self.halfstep_support!r}: valid {SIDES}")
        if not 0.0 < self.ds_fraction < 1.0:
            raise ValueError(f"gait.ds_fraction={self.ds_fraction}: must be in (0, 1)")
        if self.kind == "walk" and self.n_steps < 2:
            raise ValueError(f"gait.n_steps={self.n_steps}: a walk needs at least 2 steps")
        if self.preview_horizon < 2 * self.step_period:
            raise ValueError(f"gait.preview_horizon={self.preview_horizon}: must cover at least "
                             f"two steps ({2 * self.step_period} s)")
        if self.t_stand < self.preview_horizon:
            raise ValueError(f"gait.t_stand={self.t_stand}: must be >= gait.preview_horizon "
                             f"({self.preview_horizon} s)")
        ratio = self.preview_dt / self.dt
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError("gait.preview_dt must be a multiple of gait.dt")

    @property
    def t_double(self) -> float:
        """Double-support duration of a step, s."""
        return self.ds_fraction * self.step_period

    @property
    def t_single(self) -> float:
        """Single-support duration of a step, s."""
        return self.step_period - self.t_double


def gait_for_run(gait: GaitConfig, dt: float, duration: float) -> GaitConfig:
    """``gait`` at the control step ``dt``, its half-step window long enough for a run of
    ``duration`` s (0: the gait's length): :attr:`GaitConfig.halfstep_ds_tail` = duration −
    the single support, when that is longer than T and no tail was set."""
    g = dataclasses.replace(gait, dt=dt)
    if g.kind == "halfstep" and g.halfstep_ds_tail is None and duration > g.step_period + 1e-9:
        g = dataclasses.replace(g, halfstep_ds_tail=duration - g.t_single)
    return g


def footstep_count(kind: str, n_steps: int) -> int:
    """Footsteps of a gait of ``kind`` (walk: ``n_steps``; half-step: 1; stand: 0)."""
    return {"walk": n_steps, "halfstep": HALFSTEP_FOOTSTEPS}.get(kind, 0)
