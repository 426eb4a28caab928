"""Settings of P2, the compensator of dynamic reactions (Sect. 4.2): ``controller.compensator``.

Kept apart from the learners so that reading a config never imports them (nor their
compiled kernels; only runs with a compensator build one). Each dataclass checks its own
ranges in ``__post_init__``; the messages start with the class name, which
:func:`bipedrl.config.to_typed` turns into the key's path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

RULE_BASES = ("expert", "zero")
"""Initial ANFIS rule bases: ``expert`` (a corrective law) or ``zero`` (all consequents 0)."""
KINDS = ("none", "pi", "garic")
DISTRIBUTIONS = ("ankle", "ankle_hip_waist")


@dataclass
class GaricConfig:
    """Settings of the GARIC compensator (Sect. 4.2)."""

    gamma: float = 0.9
    """γ, discount per learner tick (eq. 4), in [0, 1]. The paper uses 0.9."""
    lam: float = 0.7
    """λ of TD(λ) (eq. 5–7), in [0, 1]; used for the critic's and the actor's traces."""
    lr_critic: float = 0.05
    """β, learning constant of the AEN weights A, B, C (dimensionless)."""
    lr_actor: float = 0.05
    """α, learning constant of the ANFIS consequents (dimensionless; outputs in torque_scale)."""
    lr_antecedent: float = 0.005
    """Learning constant of the ANFIS MF centres (dimensionless, centres in input_scale units)."""
    sigma_scale: float = 5.0
    """N·m; σ = sigma_scale·(1 − exp(−|R̂|)) (eq. 8), the largest exploration std of the SAM."""
    input_scale: float = 20.0
    """N·m; ΔM is divided by it before fuzzification (the outer MF centres sit at ±input_scale)."""
    torque_scale: float = 20.0
    """N·m; the ANFIS consequents are in its units (expert rules saturate at ±torque_scale)."""
    rule_base: str = "expert"
    """Initial consequents: ``expert`` (torque opposing ΔM, graded NB..PB) or ``zero``."""
    update_every: int = 10
    """Control steps between learner ticks (TD steps); ≥ 1. At 1 kHz, 10 → one tick per 10 ms."""
    error_scale: list[float] = field(default_factory=lambda: [0.05, 0.5])
    """Scales of the AEN's tracking-error inputs e (k = len(error_scale) inputs), in the units of
    e; the default suits e = (RMS position error, rad; RMS velocity error, rad/s)."""
    init_weight_std: float = 0.5
    """Std of the AEN's initial input→hidden weights A (B and C start at 0, so v(0) = 0)."""
    input_clip: float = 3.0
    """Fall guard: the AEN's scaled error inputs e/error_scale are clipped to ±input_clip, so a
    fall (ZMP error of metres, joint rates of rad/s) cannot blow up the critic's weights."""
    p_max: float = math.inf
    """N·m; the commanded P_dr (μ + σn) is clamped per axis to ±p_max. inf = no clamp. The toy
    plant sets it to ``robot.torque_limit_leg`` (its fall guard)."""
    td_clip: float = math.inf
    """Fall guard: the R̂ that moves the weights (eq. 7 and the actor's step) is clipped to
    ±td_clip (σ of eq. 8 still sees the raw R̂). A fall's terminal R̂ is ≈ γ/(1 − γ) times the
    penalty and, times the accumulated traces, threw the ANFIS consequents to the actuator
    limit in one tick (measured: P_dr,x 72 → 351 N·m at the first fall). The toy passes the
    largest one-step penalty (1 binary, 2 graded), whatever this key says. inf = the paper's
    unclipped rule."""
    fall_penalty: float = 1.0
    """Terminal value of a fall (:meth:`GaricCompensator.end_episode`): the critic's target
    after a fall is R̄ + γ·fall_penalty/(1 − γ), i.e. the penalty ``fall_penalty`` for ever,
    the worst a binary R can give. The toy plant sets it to its largest one-step penalty."""

    def __post_init__(self) -> None:
        for key in ("gamma", "lam"):
            if not 0.0 <= getattr(self, key) <= 1.0:
                raise ValueError(f"GaricConfig.{key} must be in [0, 1], got {getattr(self, key)}")
        for key in ("sigma_scale", "input_scale", "torque_scale"):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"GaricConfig.{key} must be > 0 N·m, got {getattr(self, key)}")
        for key in ("lr_critic", "lr_actor", "lr_antecedent", "init_weight_std", "fall_penalty"):
            if getattr(self, key) < 0.0:
                raise ValueError(f"GaricConfig.{key} must be ≥ 0, got {getattr(self, key)}")
        if self.rule_base not in RULE_BASES:
            raise ValueError(f"GaricConfig.rule_base must be one of {RULE_BASES}, "
                             f"got {self.rule_base!r}")
        if not (self.input_clip > 0.0 and self.p_max > 0.0 and self.td_clip > 0.0):
            raise ValueError("GaricConfig.input_clip, p_max and td_clip must be > 0")
        if int(self.update_every) < 1:
            raise ValueError(f"GaricConfig.update_every must be ≥ 1, got {self.update_every}")
        self.error_scale = [float(s) for s in self.error_scale]
        if not self.error_scale or min(self.error_scale) <= 0.0:
            raise ValueError(f"GaricConfig.error_scale must be non-empty and > 0, "
                             f"got {self.error_scale}")


@dataclass
class PIConfig:
    """Gains of the PI compensator of ΔM^(zmp)."""

    kp: float = 0.5
    """Kp, proportional gain, N·m of P_dr per N·m of ΔM (dimensionless), ≥ 0."""
    ki: float = 5.0
    """Ki, integral gain, 1/s, ≥ 0."""
    p_max: float = 40.0
    """N·m; clamp of the integral term and of the output per axis (anti-windup)."""

    def __post_init__(self) -> None:
        for key in ("kp", "ki"):
            if getattr(self, key) < 0.0:
                raise ValueError(f"PIConfig.{key} must be ≥ 0, got {getattr(self, key)}")
        if not self.p_max > 0.0:
            raise ValueError(f"PIConfig.p_max must be > 0 N·m, got {self.p_max}")


@dataclass
class CompensatorConfig:
    """P2: the compensator of ZMP dynamic reactions (Sect. 4.2)."""

    kind: str = "none"
    """``none`` | ``pi`` (conventional PI of ΔM, ref. [27]) | ``garic`` (the paper's learner)."""
    distribution: str = "ankle_hip_waist"
    """``ankle`` (eq. 9) or ``ankle_hip_waist`` (eq. 10)."""
    load: str = ""
    """Path of a ``policy.pt`` to resume from (empty: fresh learner)."""
    learn: bool = True
    """``false`` freezes the learner: no weight change and no exploration (σ = 0, P_dr = the
    ANFIS output μ) — the evaluation mode of baselines and generalisation tests."""
    garic: GaricConfig = field(default_factory=GaricConfig)
    """The GARIC learner (``kind=garic``); its random generator is seeded by the run's
    ``seed``."""
    pi: PIConfig = field(default_factory=PIConfig)
    """The PI compensator (``kind=pi``); its period is the run's ``dt``."""

    def validate(self) -> None:
        for key, value, valid in (("kind", self.kind, KINDS),
                                  ("distribution", self.distribution, DISTRIBUTIONS)):
            if value not in valid:
                raise ValueError(f"CompensatorConfig.{key}={value!r} is not valid; choose one "
                                 f"of: {', '.join(valid)}")
