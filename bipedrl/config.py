"""Typed configuration: the schema behind ``conf/`` (Hydra ConfigStore).

The root :class:`Config` is registered as ``schema`` and is the first entry of
``conf/config.yaml``'s defaults list, so every YAML file and every command-line
override is checked against these dataclasses: a typo (``controller.kpp=1``) or a
wrong type (``seed=abc``) fails before anything runs. :func:`to_typed` turns
Hydra's DictConfig into these objects at the entry point; nothing deeper in the
code sees a DictConfig. Units SI (m, s, rad, N, N·m, kg) unless a name says ``_deg``.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, OmegaConf

from bipedrl.balance.reinforcement import BalanceConfig
from bipedrl.control.compensator.settings import CompensatorConfig
from bipedrl.control.gains import GainConfig
from bipedrl.control.impact import ImpactConfig
from bipedrl.control.pd import PDConfig
from bipedrl.control.qref.settings import QRefConfig
from bipedrl.control.residual import ResidualConfig
from bipedrl.control.tracking import OBSERVER_ROWS
from bipedrl.errors import ConfigError
from bipedrl.gait.config import GaitConfig
from bipedrl.rl_settings import AlgoConfig, EnvConfig, TrainConfig
from bipedrl.sim.base import SimConfig, TerrainConfig
from bipedrl.sim.footpad import ContactConfig
from bipedrl.sim.toy import ToyConfig


def _choice(key: str, value: str, valid: tuple[str, ...]) -> None:
    if value not in valid:
        raise ConfigError(f"{key}={value!r} is not valid; choose one of: {', '.join(valid)}")


@dataclass
class GroupScale:
    """Model error of one link group: factors on its masses and inertias in the controller's
    model (1.0 = exact)."""

    mass: float = 1.0
    """Factor on the group's link masses."""
    inertia: float = 1.0
    """Factor on the group's inertia tensors."""


@dataclass
class ModelError:
    """Per link group model error of the controller (on top of ``model_mass_scale``)."""

    trunk: GroupScale = field(default_factory=GroupScale)
    """Lower and upper trunk, head."""
    legs: GroupScale = field(default_factory=GroupScale)
    """Feet, ankle links, shins, thighs."""
    arms: GroupScale = field(default_factory=GroupScale)
    """Upper arms, forearms, hands."""


LINK_GROUPS = {"trunk": ("lower_trunk", "upper_trunk", "head"),
               "legs": ("foot", "ankle", "shin", "thigh"),
               "arms": ("upper_arm", "forearm", "hand")}
"""Table 1's links in the groups of :class:`ModelError`."""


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
    model_error: ModelError = field(default_factory=ModelError)
    """Per group model error, e.g. ``robot.model_error.trunk.mass=1.2``: the controller thinks
    the trunk 20 % heavier than it is."""
    torque_limit_leg: float = 400.0
    """Actuator limit of the 12 leg joints, N·m."""
    torque_limit_upper: float = 200.0
    """Actuator limit of waist and arm joints, N·m."""


@dataclass
class ControllerConfig(PDConfig):
    """The controller mix of Fig. 4 (the stand-in PD's gains are inherited from
    :class:`~bipedrl.control.pd.PDConfig`: ``controller.kp_leg`` …)."""

    name: str = "stand_pd"
    """Name of the mix (the file in conf/controller/)."""
    tracking: str = "pd"
    """P1: ``pd`` (joint PD + gravity compensation, the stand-in) or ``computed_torque`` (eq. 3)."""
    gains: GainConfig = field(default_factory=GainConfig)
    """Computed torque (eq. 3): closed-loop poles per joint group, f(s) = s² + k_v s + k_p."""
    observer_tau: float = 0.0
    """P1's model-error observer (:mod:`bipedrl.control.tracking`): the residual of the
    model's equation of motion over the last step, low-passed with this time constant (s),
    added to ĥ in eq. 3; 0 = off. Needs ``tracking=computed_torque``."""
    observer_rows: str = "all"
    """What the observer observes: ``all`` the rows of the generalized force; ``weight`` the
    base's vertical force only (a mass error's missing weight; a push on the trunk is
    horizontal and does not show there)."""
    compensator: CompensatorConfig = field(default_factory=CompensatorConfig)
    """P2."""
    impact: bool = False
    """P3 on: the impact-force PI at the landing foot (eq. 11–14), switched by K at each
    touch-down; needs ``tracking=computed_torque``."""
    p3: ImpactConfig = field(default_factory=ImpactConfig)
    """P3's gains, axes and switching window."""
    qref: bool = False
    """Sect. 4.4: P1 tracks q_ref instead of q0; needs ``tracking=computed_torque`` and a
    gait."""
    stabilizer: QRefConfig = field(default_factory=QRefConfig)
    """Settings of q_ref (:mod:`bipedrl.control.qref`: the footholds, the swing targets, the
    ankle CoP/DCM loop)."""
    residual: ResidualConfig = field(default_factory=ResidualConfig)
    """A learned residual on q_ref (``hybrid_residual``: ``controller.residual.load=``)."""

    def validate(self) -> None:
        super().validate()
        _choice("controller.tracking", self.tracking, ("pd", "computed_torque"))
        if self.qref and self.tracking != "computed_torque":
            raise ConfigError("controller.qref needs controller.tracking=computed_torque")
        if self.observer_tau < 0.0:
            raise ConfigError(f"controller.observer_tau={self.observer_tau}: a time constant, "
                              "s, >= 0 (0 = off)")
        _choice("controller.observer_rows", self.observer_rows, OBSERVER_ROWS)
        if self.observer_tau > 0.0 and self.tracking != "computed_torque":
            raise ConfigError("controller.observer_tau > 0 needs "
                              "controller.tracking=computed_torque (it corrects eq. 3's model)")
        if self.residual.load and not self.qref:
            raise ConfigError("controller.residual.load needs controller.qref=true (the "
                              "residual acts on q_ref)")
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
class Impulse:
    """A push given as an impulse at a phase of a step of the gait (world frame)."""

    step: int = 0
    """Step of the gait (0-based); step k ends at its nominal heel strike k."""
    phase: float = 0.5
    """When in the step, 0–1: 0 = one step period before the heel strike, 1 = at it."""
    impulse: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Impulse vector in the world frame, N·s (applied as a constant force over duration)."""
    duration: float = 0.05
    """Time over which the impulse is spread, s."""
    link: str = "upper_trunk"
    """Body it acts on (a URDF link name)."""
    point: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Application point in the link frame, m."""

    def as_push(self, heel_strikes: list[float], step_period: float) -> Push:
        """The :class:`Push` this impulse is, for a gait with these heel-strike times, s."""
        if not 0 <= self.step < len(heel_strikes):
            raise ValueError(f"disturbance.impulses: step {self.step} is not a step of this "
                             f"gait (0..{len(heel_strikes) - 1})")
        start = heel_strikes[self.step] - (1.0 - self.phase) * step_period
        return Push(link=self.link, force=[i / self.duration for i in self.impulse],
                    point=list(self.point), start=max(0.0, start), duration=self.duration)


PUSH_DIRECTIONS = {"sagittal": (1.0, 0.0, 0.0), "lateral": (0.0, 1.0, 0.0)}
"""Unit directions of :class:`GridPush`, world frame (+x forward, +y to the left)."""


@dataclass
class GridPush:
    """One push given by scalars, so that a sweep can grid it (``robust_push``): an impulse of
    ``impulse`` N·s at the trunk, along ``direction``, at ``phase`` of step ``step``."""

    impulse: float = 0.0
    """Magnitude, N·s (0 = no push)."""
    direction: str = "sagittal"
    """``sagittal`` (+x, forward) or ``lateral`` (+y, to the left)."""
    phase: float = 0.5
    """When in the step, 0–1 (as :class:`Impulse`)."""
    step: int = 0
    """Step of the gait (0-based)."""
    duration: float = 0.05
    """Time over which the impulse is spread, s."""

    def as_impulse(self) -> Impulse | None:
        if not self.impulse:
            return None
        if self.direction not in PUSH_DIRECTIONS:
            raise ValueError(f"GridPush.direction={self.direction!r} is not valid; choose one "
                             f"of: {', '.join(PUSH_DIRECTIONS)}")
        d = PUSH_DIRECTIONS[self.direction]
        return Impulse(step=self.step, phase=self.phase, duration=self.duration,
                       impulse=[self.impulse * x for x in d], point=[0.0, 0.0, 0.3])

    def validate(self) -> None:
        if self.direction not in PUSH_DIRECTIONS:
            raise ValueError(f"GridPush.direction={self.direction!r} is not valid; choose one "
                             f"of: {', '.join(PUSH_DIRECTIONS)}")


@dataclass
class DisturbanceConfig:
    """Perturbations the controller does not know of."""

    pushes: list[Push] = field(default_factory=list)
    """Pushes applied during the run."""
    impulses: list[Impulse] = field(default_factory=list)
    """Pushes as impulses at a phase of a step of the gait (gait runs)."""
    test_push: GridPush = field(default_factory=GridPush)
    """One more impulse, given by scalars (a sweep grids it: ``robust_push``)."""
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
    """Episodes run back to back; a learner keeps its weights across them. A fall ends its
    episode only (the next restarts from the start state); summary.csv is the last episode's,
    learning.csv has one row per episode."""
    plant: str = "biped"
    """``biped`` (the 20-DOF robot in PyBullet), ``toy`` (the reduced balance plant of issue 6)
    or ``none`` (record the nominal gait alone, no physics: ``experiment=nominal``)."""
    toy: ToyConfig = field(default_factory=ToyConfig)
    """Parameters of the toy plant (``plant=toy``)."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    """The physics engine of ``plant=biped`` (``sim=pybullet`` | ``sim=mujoco``)."""
    gait: GaitConfig = field(default_factory=lambda: GaitConfig(kind="stand"))
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    fall: FallConfig = field(default_factory=FallConfig)
    balance: BalanceConfig = field(default_factory=BalanceConfig)
    recording: RecordingConfig = field(default_factory=RecordingConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    """The Gymnasium env's episode conditions and reward (:mod:`bipedrl.envs`)."""
    algo: AlgoConfig = field(default_factory=AlgoConfig)
    """``bipedrl train``'s algorithm (the ``algo`` group)."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """``bipedrl train``'s budget (``total_steps=`` is short for ``train.total_steps=``)."""

    def validate(self) -> Config:
        if not (1e-4 <= self.dt <= 0.01):
            raise ConfigError(f"dt must be within [1e-4, 0.01] s, got {self.dt}")
        if self.duration < 0 or (self.duration == 0 and self.gait.kind == "stand"):
            raise ConfigError(f"duration must be > 0 s (or 0 with a gait: its length), "
                              f"got {self.duration}")
        if self.duration > 0 and round(self.duration / self.dt) < 1:  # issue 30 item 7
            raise ConfigError(f"duration must be at least one control period (dt = {self.dt} "
                              f"s), got {self.duration}: no step would be simulated")
        if self.episodes < 1:
            raise ConfigError(f"episodes must be >= 1, got {self.episodes}")
        _choice("plant", self.plant, ("biped", "toy", "none"))
        for _path, part in _components(self):  # each component checks its own fields
            check = getattr(part, "validate", None)
            if check is not None:
                try:
                    check()
                except ConfigError:
                    raise
                except ValueError as e:
                    raise ConfigError(_with_path(str(e))) from None
        from bipedrl.validate import check_values

        check_values(self)  # every number finite and in its range (issue 14)
        return self


def _components(obj: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted path, dataclass) of every nested config dataclass under ``obj``, parents first."""
    out = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            path = f"{prefix}{f.name}"
            out.append((path, v))
            out += _components(v, path + ".")
    return out


@functools.cache
def _class_paths() -> dict[str, str]:
    """Class name -> dotted key path in the schema (a component's own error messages start with
    its class name; the user sees the key)."""
    return {type(v).__name__: path for path, v in _components(Config(name="schema"))}


def _with_path(msg: str) -> str:
    """``msg`` with a leading ``ClassName.`` replaced by the key path of that component."""
    head, dot, rest = msg.partition(".")
    path = _class_paths().get(head)
    return f"{path}.{rest}" if dot and path else msg


def conf_dir() -> Path:
    """The config directory: ``conf/`` of the checkout (editable install) or the copy packaged
    in the wheel as ``bipedrl/conf``."""
    here = Path(__file__).resolve().parent
    for cand in (here.parent / "conf", here / "conf"):
        if (cand / "config.yaml").is_file() and (cand / "experiment").is_dir():
            return cand
    raise FileNotFoundError("bipedrl's conf/ directory is not installed")


def group_options(group: str) -> list[str]:
    """The options of a config group (the YAML files in ``conf/<group>/``)."""
    return sorted(p.stem for p in (conf_dir() / group).glob("*.yaml"))


def compose(overrides: list[str]) -> Config:
    """A typed config from conf/ with ``overrides`` (as ``bipedrl run`` would build it)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    register()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = to_typed(hydra_compose(config_name="config", overrides=overrides))
    GlobalHydra.instance().clear()
    return cfg


def register() -> None:
    """Register the schema in Hydra's ConfigStore (idempotent: once a process, since storing
    builds the schema's OmegaConf tree, ≈ 40 ms, and ``bipedrl run`` asks twice; Hydra hands
    out deep copies of what is stored)."""
    store = ConfigStore.instance()
    if "schema.yaml" not in store.repo:
        store.store(name="schema", node=Config)


def to_yaml(cfg: Any) -> str:
    """The YAML of the config dataclass ``cfg`` exactly as
    ``OmegaConf.to_yaml(OmegaConf.structured(cfg))`` writes it (the run's config in log.mcap),
    made from the dataclasses: ≈ 8 ms, where building the OmegaConf tree first took ≈ 50–100
    (issue 26: start-up). As OmegaConf makes it, a float field (or list item) holding an int
    is written as that float."""
    import yaml
    from omegaconf._utils import get_omega_conf_dumper

    return yaml.dump(_plain(cfg, type(cfg)), default_flow_style=False, allow_unicode=True,
                     sort_keys=False, Dumper=get_omega_conf_dumper())


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    import typing

    return typing.get_type_hints(cls)


def _plain(value: Any, hint: Any) -> Any:
    """``value`` (of the annotation ``hint``) as the plain dicts, lists and scalars of
    :func:`to_yaml`."""
    import typing

    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        hints = _hints(type(value))
        return {f.name: _plain(getattr(value, f.name), hints[f.name])
                for f in dataclasses.fields(value)}
    if isinstance(value, list | tuple):
        args = typing.get_args(hint)
        return [_plain(v, args[0] if args else Any) for v in value]
    if isinstance(value, int) and not isinstance(value, bool) and (
            hint is float or float in typing.get_args(hint)):
        return float(value)
    return value


def to_typed(cfg: Any) -> Config:
    """DictConfig -> validated :class:`Config` (the only place a DictConfig is read)."""
    from bipedrl.validate import check_values

    check_values(cfg)  # before a dataclass's __post_init__ divides by gait.dt=0 (issue 14)
    try:
        obj = OmegaConf.to_object(cfg)
    except ValueError as e:  # a __post_init__ check of a nested dataclass (e.g. GaitConfig)
        raise ConfigError(_with_path(str(e))) from None
    if not isinstance(obj, Config):
        obj = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(Config), cfg))
    assert isinstance(obj, Config)
    return obj.validate()
