"""Typed configuration: the schema behind ``conf/`` (Hydra ConfigStore).

The root :class:`Config` is registered as ``schema`` and is the first entry of
``conf/config.yaml``'s defaults list, so every YAML file and every command-line
override is checked against these dataclasses: a typo (``controller.kpp=1``) or a
wrong type (``seed=abc``) fails before anything runs. :func:`to_typed` turns
Hydra's DictConfig into these objects at the entry point; nothing deeper in the
code sees a DictConfig. Units SI (m, s, rad, N, N·m, kg) unless a name says ``_deg``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from bipedrl.control.compensator.garic import GaricConfig
from bipedrl.control.compensator.pi import PIConfig
from bipedrl.control.double_support import ForceSplitConfig
from bipedrl.control.gains import GainConfig
from bipedrl.control.qref import QRefConfig
from bipedrl.gait.config import GaitConfig
from bipedrl.sim.footpad import FootpadParams


class ConfigError(ValueError):
    """A configuration value is out of range or inconsistent; the message names the key."""


def _choice(key: str, value: str, valid: tuple[str, ...]) -> None:
    if value not in valid:
        raise ConfigError(f"{key}={value!r} is not valid; choose one of: {', '.join(valid)}")


@dataclass
class RobotConfig:
    """The robot (plant) and the controller's estimate of it."""

    name: str = "table1"
    """Parameter set; ``table1`` is the paper's Table 1 (78.66 kg as printed)."""
    model_mass_scale: float = 1.0
    """Factor on every link mass in the CONTROLLER's model (1.0 = exact); the plant keeps
    Table 1."""
    model_inertia_scale: float = 1.0
    """Factor on every inertia tensor in the controller's model."""
    torque_limit_leg: float = 400.0
    """Actuator limit of the 12 leg joints, N·m."""
    torque_limit_upper: float = 200.0
    """Actuator limit of waist and arm joints, N·m."""


@dataclass
class ContactConfig:
    """Foot–ground contact of the plant."""

    kind: str = "rigid"
    """``footpad``: the paper's elastic pad computed by bipedrl (Fig. 1b); ``rigid``: PyBullet's own
    contact on sole corner spheres."""
    k: float = FootpadParams.k
    """Footpad: vertical linear spring per corner, N/m (stiffens as δ → thickness)."""
    lam: float = FootpadParams.lam
    """Footpad: Hunt–Crossley damping per corner (F = lam·δ·δ̇), N·s/m²."""
    c0: float = FootpadParams.c0
    """Footpad: linear vertical damper per corner (never pulling), N·s/m."""
    k_m: float = FootpadParams.k_m
    """Footpad: Maxwell-arm spring per corner (rubber's high-frequency stiffening), N/m."""
    tau_m: float = FootpadParams.tau_m
    """Footpad: Maxwell-arm relaxation time c_m/k_m, s."""
    thickness: float = FootpadParams.thickness
    """Footpad: pad thickness; the spring stiffens as the deflection approaches it, m."""
    k_t: float = FootpadParams.k_t
    """Footpad: horizontal spring per corner (heel/toe units), N/m."""
    d_t: float = FootpadParams.d_t
    """Footpad: horizontal damper per corner, N·s/m."""
    mu: float = FootpadParams.mu
    """Coulomb friction coefficient (footpad and rigid)."""
    sensor_noise: float = 0.0
    """Standard deviation of Gaussian noise on each sole sensor F1..F4, N (0 = off)."""

    def validate(self) -> None:
        _choice("contact.kind", self.kind, ("footpad", "rigid"))
        for key in ("k", "thickness", "mu"):
            if getattr(self, key) <= 0:
                raise ConfigError(f"contact.{key} must be > 0, got {getattr(self, key)}")


@dataclass
class TerrainConfig:
    """The ground plane. The nominal gait is planned for flat ground; a slope is the unknown
    perturbation of the paper's Sect. 5."""

    slope_x_deg: float = 0.0
    """γ1, longitudinal inclination (positive: uphill in +x), degrees."""
    slope_y_deg: float = 0.0
    """γ2, lateral inclination (positive: the ground rises towards +y), degrees."""

    def validate(self) -> None:
        for key in ("slope_x_deg", "slope_y_deg"):
            if abs(getattr(self, key)) > 20.0:
                raise ConfigError(f"terrain.{key} must be within ±20 degrees")


@dataclass
class CompensatorConfig:
    """P2: the compensator of ZMP dynamic reactions (Sect. 4.2)."""

    kind: str = "none"
    """``none`` | ``pi`` (conventional PI of ΔM, ref. [27]) | ``garic`` (the paper's learner)."""
    distribution: str = "ankle_hip_waist"
    """``ankle`` (eq. 9) or ``ankle_hip_waist`` (eq. 10)."""
    rule_base: str = "expert"
    """ANFIS initial consequents: ``expert`` or ``zero``."""
    load: str = ""
    """Path of a ``policy.pt`` to resume from (empty: fresh learner)."""
    gamma: float = GaricConfig.gamma
    """γ, discount per learner tick (eq. 4)."""
    lam: float = GaricConfig.lam
    """λ of TD(λ) (eq. 5–7)."""
    lr_critic: float = GaricConfig.lr_critic
    """Learning constant of the AEN weights A, B, C (dimensionless)."""
    lr_actor: float = GaricConfig.lr_actor
    """Learning constant of the ANFIS consequents (dimensionless)."""
    lr_antecedent: float = GaricConfig.lr_antecedent
    """Learning constant of the ANFIS membership-function centres (dimensionless)."""
    sigma_scale: float = GaricConfig.sigma_scale
    """SAM: σ = sigma_scale·(1 − exp(−|R̂|)) (eq. 8), N·m."""
    input_scale: float = GaricConfig.input_scale
    """ΔM scale of the ANFIS inputs (outer MF centres), N·m."""
    torque_scale: float = GaricConfig.torque_scale
    """Unit of the ANFIS consequents (expert rules saturate there), N·m."""
    update_every: int = GaricConfig.update_every
    """Control steps between learner ticks (1 = every step)."""
    error_scale: list[float] = field(default_factory=lambda: [0.05, 0.5])
    """AEN input scales of (RMS position error rad, RMS velocity error rad/s)."""
    pi_kp: float = PIConfig.kp
    """PI compensator: proportional gain on ΔM (dimensionless)."""
    pi_ki: float = PIConfig.ki
    """PI compensator: integral gain on ΔM, 1/s."""
    pi_max: float = PIConfig.p_max
    """PI compensator: output and integral clamp, N·m."""

    def pi_config(self, dt: float = 1e-3) -> PIConfig:
        """The PI compensator's settings (the one place that maps these fields)."""
        return PIConfig(kp=self.pi_kp, ki=self.pi_ki, dt=dt, p_max=self.pi_max)

    def garic_config(self, seed: int = 0, **extra: Any) -> GaricConfig:
        """The GARIC learner's settings; ``extra`` sets fields these keys do not cover."""
        return GaricConfig(gamma=self.gamma, lam=self.lam, lr_critic=self.lr_critic,
                           lr_actor=self.lr_actor, lr_antecedent=self.lr_antecedent,
                           sigma_scale=self.sigma_scale, input_scale=self.input_scale,
                           torque_scale=self.torque_scale,
                           rule_base=self.rule_base,  # type: ignore[arg-type]
                           seed=seed, update_every=self.update_every,
                           error_scale=list(self.error_scale), **extra)

    def validate(self) -> None:
        _choice("controller.compensator.kind", self.kind, ("none", "pi", "garic"))
        _choice("controller.compensator.distribution", self.distribution,
                ("ankle", "ankle_hip_waist"))
        _choice("controller.compensator.rule_base", self.rule_base, ("expert", "zero"))
        try:  # the learners' own range checks, at start-up rather than when the run builds
            self.pi_config()
            self.garic_config()
        except ValueError as e:
            msg = str(e)
            for a, b in (("PIConfig.kp", "pi_kp"), ("PIConfig.ki", "pi_ki"),
                         ("PIConfig.p_max", "pi_max"), ("GaricConfig.", "")):
                msg = msg.replace(a, b)
            raise ConfigError(f"controller.compensator.{msg}") from None


@dataclass
class ImpactConfig:
    """P3, the impact-force PI at the landing foot (eq. 11–14, :mod:`bipedrl.control.impact`)."""

    omega_n: float = 6.0
    """Pole placement of f_j(s) = s² + k_pf s + k_if: natural frequency ω, rad/s
    (k_if = ω², s⁻²). Measured on ``flat_halfstep``: 4–6 cut the landing peak by 30 %; 10
    and more lift the foot off the pad and it lands again harder (README, P3)."""
    zeta: float = 1.0
    """Damping ratio ζ (k_pf = 2ζω, s⁻¹)."""
    axes: list[str] = field(default_factory=lambda: ["fz"])
    """Components of ΔF fed back, among fx fy fz mx my mz (the others get no feedback);
    adding mx, my raised the peak (measured)."""
    window: float = 0.05
    """K ≠ 0 for this long after a measured touch-down, s (the impact; 0.08 s already let the
    correction lift the foot, measured)."""
    f_max: float = 400.0
    """Cap on the force part of the correction F_c, N."""
    m_max: float = 60.0
    """Cap on the moment part of F_c, N·m."""
    fade: float = 1.0
    """K ramps from 1 to 0 over this fraction of the window (a step back to 0 throws the
    foot: P1 then pulls it back onto the nominal path at once)."""

    def validate(self) -> None:
        from bipedrl.control.impact import impact_gains

        try:
            impact_gains(self.omega_n, self.zeta, self.axes, self.window, self.f_max, self.m_max,
                         self.fade)
        except ValueError as e:
            raise ConfigError(f"controller.p3: {e}") from None


@dataclass
class ControllerConfig:
    """The controller mix of Fig. 4."""

    name: str = "stand_pd"
    """Name of the mix (the file in conf/controller/)."""
    tracking: str = "pd"
    """P1: ``pd`` (joint PD + gravity compensation, the stand-in) or ``computed_torque`` (eq. 3)."""
    kp_leg: float = 3000.0
    """PD: stiffness of the leg joints, N·m/rad."""
    kd_leg: float = 20.0
    """PD: damping of the leg joints, N·m·s/rad. On the footpad 60 made the standing robot
    chatter at 1 ms (measured; the hip-yaw axis sees only the leg's small inertia about its
    own length, ≈ 0.04 kg·m², so explicit damping is bounded by about 2·I/dt)."""
    kd_ankle: float = 5.0
    """PD: damping of the ankle roll and pitch joints, N·m·s/rad. At dt = 1 ms the light foot
    bounds it: above about 2·I/dt ≈ 12 N·m·s/rad (I ≈ 0.006–0.009 kg·m² about the ankle axes)
    explicit joint damping destabilises a foot that is not held by a rigid contact."""
    kp_upper: float = 1500.0
    """PD: stiffness of waist and arm joints, N·m/rad."""
    kd_upper: float = 30.0
    """PD: damping of waist and arm joints, N·m·s/rad."""
    gravity_compensation: bool = True
    """PD: add the model's static joint torques (feet on the ground) to the PD."""
    gains: GainConfig = field(default_factory=GainConfig)
    """Computed torque (eq. 3): closed-loop poles per joint group, f(s) = s² + k_v s + k_p."""
    compensator: CompensatorConfig = field(default_factory=CompensatorConfig)
    """P2."""
    impact: bool = False
    """P3 on: the impact-force PI at the landing foot (eq. 11–14), switched by K at each
    touch-down; needs ``tracking=computed_torque``."""
    p3: ImpactConfig = field(default_factory=ImpactConfig)
    """P3's gains, axes and switching window."""
    qref: bool = False
    """Sect. 4.4: P1 tracks q_ref from whole-body COG balancing (:mod:`bipedrl.control.qref`)
    instead of q0; needs ``tracking=computed_torque`` and a gait."""
    balancing: QRefConfig = field(default_factory=QRefConfig)
    """The q_ref generator's tasks, gains and phase logic."""
    force_split: bool = False
    """Double support at the force level (:mod:`bipedrl.control.double_support`): P2 pauses
    while both feet carry load, a per-foot wrench PI (eq. 11–14 on both feet) acts instead."""
    split: ForceSplitConfig = field(default_factory=ForceSplitConfig)
    """The per-foot wrench PI of double support."""

    def validate(self) -> None:
        _choice("controller.tracking", self.tracking, ("pd", "computed_torque"))
        if self.kd_ankle > 12.0:
            raise ConfigError("controller.kd_ankle must be <= 12 N·m·s/rad at dt = 1 ms "
                              "(2·I/dt of the foot); larger destabilises the foot")
        self.compensator.validate()
        self.p3.validate()
        if (self.qref or self.force_split) and self.tracking != "computed_torque":
            raise ConfigError("controller.qref / controller.force_split need "
                              "controller.tracking=computed_torque")
        if self.impact and self.tracking != "computed_torque":
            raise ConfigError("controller.impact=true needs controller.tracking=computed_torque "
                              "(P3 uses its model update)")


@dataclass
class Push:
    """A force applied to a body for a while (world frame)."""

    link: str = "upper_trunk"
    """Body the force acts on (a URDF link name)."""
    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Force vector in the world frame, N."""
    point: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Application point in the link frame, m."""
    start: float = 0.0
    """Start time, s."""
    duration: float = 0.1
    """Duration, s."""


@dataclass
class DisturbanceConfig:
    """Perturbations the controller does not know of."""

    pushes: list[Push] = field(default_factory=list)
    """Pushes applied during the run."""
    dq0_paper: list[float] = field(default_factory=list)
    """Initial joint deviations Δq in the paper's numbering 1..(≤18), rad (Sect. 5); empty =
    none."""
    dq0_sign: float = -1.0
    """Sign that maps the paper's Δq into bipedrl's joint convention. Applied as printed (+1),
    every non-zero component of the paper's vector drives the swing foot into the ground at
    lift-off (measured: 31 mm deep at the heel), which no real initial state of a half-step
    has; with −1 (the paper's angles counted the other way round) the swing foot starts
    11–36 mm above the ground. See the README."""
    payload_kg: float = 0.0
    """Mass added to the upper trunk of the plant only, kg."""


@dataclass
class FallConfig:
    """When an episode counts as a fall."""

    max_tilt_deg: float = 45.0
    """Trunk tilt from vertical above which the robot has fallen, degrees."""
    min_pelvis_height: float = 0.6
    """Pelvis height above the ground below which the robot has fallen, m."""
    non_foot_contact: bool = True
    """Any non-foot body touching the ground is a fall."""


@dataclass
class BalanceConfig:
    """ZMP safety zones (Fig. 3b) as inward margins from the support polygon edge, m."""

    z0_margin: float = 0.04
    """Margin of Z0, the innermost zone, m."""
    z1_margin: float = 0.025
    """Margin of Z1, the safety zone that ``in_safety_zone`` reports, m."""
    z2_margin: float = 0.01
    """Margin of Z2, m."""
    zmp_error_limit: float = 0.02
    """|ZMP error| above which the external reinforcement R = 1, m."""
    reinforcement: str = "binary"
    """The learner's external reinforcement: ``binary`` (the paper: R = 1 when |ZMP error| >
    zmp_error_limit, else 0) or ``graded`` (beyond the paper, the "fuzzy external
    reinforcement" its conclusion names as future work: R = min(|ZMP error| / limit, 2)).
    The ``R`` column of metrics.csv is always the binary one, so runs compare on one measure."""

    def validate(self) -> None:
        _choice("balance.reinforcement", self.reinforcement, ("binary", "graded"))


@dataclass
class RecordingConfig:
    """What a run writes."""

    mcap: bool = True
    """Write ``log.mcap``."""
    tf_period: float = 0.01
    """Period of ``/tf`` messages in the MCAP, s (every other topic: every control step)."""
    progress: str = "auto"
    """Progress bar: ``auto`` (only on a terminal, single run), ``on``, ``off``."""

    def validate(self) -> None:
        _choice("recording.progress", self.progress, ("auto", "on", "off"))


@dataclass
class ToyConfig:
    """The reduced balance plant of issue 6: one foot on the footpad carrying an inverted
    pendulum (the upper body of Table 1) on a 2-DOF ankle (roll, pitch)."""

    mass: float = 50.06
    """Pendulum mass: lower + upper trunk, head and arms of Table 1, kg."""
    com_height: float = 0.6
    """Height of the pendulum's centre of mass above the ankle axes, m."""
    inertia: list[float] = field(default_factory=lambda: [3.0, 3.0, 0.4])
    """Pendulum inertia about its COM (I_x, I_y, I_z), kg·m²."""
    kp: float = 2000.0
    """Ankle PD stiffness that holds the flat-ground posture, N·m/rad."""
    kd: float = 5.0
    """Ankle PD damping, N·m·s/rad (bounded by the light foot, see ControllerConfig.kd_ankle)."""
    kd_trunk: float = 200.0
    """Velocity gain of the posture PD on the joint rates measured by the pendulum's gyro,
    N·m·s/rad (the joint-rate damping the light foot forbids at the ankle encoder; raises the
    pendulum's damping ratio from ≈ 0.03 to ≈ 0.45). No ZMP or force feedback."""
    p_dr_filter: float = 0.1
    """Time constant of the first-order low-pass between the compensator and the ankle, s."""
    start: str = "balance"
    """``balance``: at rest in the PD's static balance on the slope; ``upright``: pendulum along
    the world vertical (a transient the flat-ground PD answers with a ≈ 100 N·m step)."""


@dataclass
class Config:
    """Root of a bipedrl run."""

    name: str = MISSING
    """Experiment name (set by the file in conf/experiment/)."""
    seed: int = 0
    """Seed of every random generator (noise, SAM, learner initialisation)."""
    duration: float = 2.0
    """Length of one episode, s; 0 = the length of the nominal gait."""
    dt: float = 0.001
    """Control and physics period, s (1 kHz)."""
    episodes: int = 1
    """Episodes run back to back; a learner keeps its weights across them."""
    plant: str = "biped"
    """``biped`` (the 20-DOF robot in PyBullet), ``toy`` (the reduced balance plant of issue 6)
    or ``none`` (record the nominal gait alone, no physics: ``experiment=nominal``)."""
    toy: ToyConfig = field(default_factory=ToyConfig)
    """Parameters of the toy plant (``plant=toy``)."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    gait: GaitConfig = field(default_factory=lambda: GaitConfig(kind="stand"))
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    fall: FallConfig = field(default_factory=FallConfig)
    balance: BalanceConfig = field(default_factory=BalanceConfig)
    recording: RecordingConfig = field(default_factory=RecordingConfig)

    def validate(self) -> Config:
        if not (1e-4 <= self.dt <= 0.01):
            raise ConfigError(f"dt must be within [1e-4, 0.01] s, got {self.dt}")
        if self.duration < 0 or (self.duration == 0 and self.gait.kind == "stand"):
            raise ConfigError(f"duration must be > 0 s (or 0 with a gait: its length), "
                              f"got {self.duration}")
        if self.episodes < 1:
            raise ConfigError(f"episodes must be >= 1, got {self.episodes}")
        _choice("plant", self.plant, ("biped", "toy", "none"))
        for part in (self.contact, self.terrain, self.controller, self.recording, self.balance):
            part.validate()
        return self


def register() -> None:
    """Register the schema in Hydra's ConfigStore (idempotent)."""
    ConfigStore.instance().store(name="schema", node=Config)


def to_typed(cfg: Any) -> Config:
    """DictConfig -> validated :class:`Config` (the only place a DictConfig is read)."""
    try:
        obj = OmegaConf.to_object(cfg)
    except ValueError as e:  # a __post_init__ check of a nested dataclass (e.g. GaitConfig)
        raise ConfigError(str(e)) from None
    if not isinstance(obj, Config):
        obj = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(Config), cfg))
    assert isinstance(obj, Config)
    return obj.validate()
