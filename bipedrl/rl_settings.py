"""Settings of ``bipedrl train`` (:mod:`bipedrl.learn`) and of its Gymnasium env
(:mod:`bipedrl.envs`): the algorithm (the ``algo`` group), the run's budget, the episode
conditions and the reward. Composed by :mod:`bipedrl.config` as ``algo``, ``train`` and
``env`` (a leaf module: envs and learn import the config, which imports this). Units SI
unless a name says ``_deg``; a range is ``[lo, hi]`` (drawn uniformly per episode from the
env's seeded generator) or empty (the experiment's own value, every episode)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class AlgoConfig:
    """A stable-baselines3 algorithm and its hyperparameters (conf/algo/), or ``garic``: the
    paper's P2 learner itself over the same episodes (no network; the settings below unused)."""

    name: str = "ppo"
    """``ppo``, ``sac`` or ``garic``."""
    learning_rate: float = 3e-4
    """Adam step size, 1."""
    gamma: float = 0.99
    """Discount per env step, 1."""
    net_arch: list[int] = field(default_factory=lambda: [64, 64])
    """Hidden layers of the actor and the critic."""
    n_steps: int = 1024
    """PPO: env steps per rollout."""
    batch_size: int = 64
    """Minibatch size."""
    n_epochs: int = 10
    """PPO: epochs per rollout."""
    gae_lambda: float = 0.95
    """PPO: λ of the advantage estimate."""
    clip_range: float = 0.2
    """PPO: the ratio's clip."""
    ent_coef: float = 0.0
    """PPO: entropy bonus."""
    log_std_init: float = -2.0
    """PPO: initial log σ of the Gaussian policy (−2: σ ≈ 0.14 of the action bound; with −1,
    σ ≈ 0.37, the exploring policy's white noise threw the walk down in every training episode
    after ≈ 2.5 s, measured)."""
    buffer_size: int = 100_000
    """SAC: replay buffer, transitions."""
    learning_starts: int = 1000
    """SAC: env steps before the first update."""

    def __post_init__(self) -> None:
        if self.name not in ("ppo", "sac", "garic"):
            raise ValueError(f"AlgoConfig.name={self.name!r} is not valid; choose one of: "
                             "ppo, sac, garic")


@dataclass
class TrainConfig:
    """The budget and bookkeeping of one training run."""

    total_steps: int = 100_000
    """Env steps to train for."""
    eval_every: int = 5000
    """Env steps between evaluations (one row of learning.csv each)."""
    eval_episodes: int = 2
    """Episodes per evaluation (deterministic policy, conditions from ``eval_seed``)."""
    eval_seed: int = 10_000
    """Seed of the evaluation episodes' conditions (the same each evaluation)."""
    checkpoint_every: int = 20_000
    """Env steps between checkpoints (checkpoints/), 0 = none."""
    progress: bool = True
    """tqdm progress bar."""

    def __post_init__(self) -> None:
        if self.total_steps < 1 or self.eval_every < 1 or self.eval_episodes < 1:
            raise ValueError("TrainConfig.total_steps, eval_every and eval_episodes must be "
                             ">= 1")


def _range(key: str, r: list[float]) -> None:
    if r and (len(r) != 2 or not r[0] <= r[1]):
        raise ValueError(f"EpisodeConditions.{key} must be [] or [lo, hi] with lo <= hi, "
                         f"got {r}")


@dataclass
class EpisodeConditions:
    """What each episode is drawn from (per reset, seeded)."""

    slope_x_deg: list[float] = field(default_factory=list)
    """Range of the longitudinal slope γ1, degrees."""
    slope_y_deg: list[float] = field(default_factory=list)
    """Range of the lateral slope γ2, degrees."""
    slope_holdout_deg: list[float] = field(default_factory=list)
    """[γ1, γ2, r], degrees: slopes within r of (γ1, γ2) are held out of the draws (drawn
    again), so that an evaluation there (``slope_walk``: 3°, 2°) is on ground never trained
    on; [] = none."""
    push_impulse: list[float] = field(default_factory=list)
    """Range of the magnitude of one trunk push (``disturbance.test_push``), N·s; its
    direction (sagittal / lateral, either sign) and phase 0–1 are drawn too."""
    push_steps: list[int] = field(default_factory=lambda: [1, 8])
    """[first, last] gait step (0-based) the push falls in."""
    push_directions: list[str] = field(default_factory=lambda: ["sagittal", "lateral"])
    """The directions a push's is drawn from (``sagittal``, ``lateral``), either sign each."""
    push_phase: list[float] = field(default_factory=lambda: [0.0, 1.0])
    """Range of the push's phase within its step's single support, 0..1."""
    model_mass_scale: list[float] = field(default_factory=list)
    """Range of the controller model's mass factor (``robot.model_mass_scale``), 1."""
    sensor_noise: list[float] = field(default_factory=list)
    """Range of the sole sensors' noise σ (``contact.sensor_noise``), N."""

    def __post_init__(self) -> None:
        for key in ("slope_x_deg", "slope_y_deg", "push_impulse", "model_mass_scale",
                    "sensor_noise"):
            _range(key, getattr(self, key))
        _range("push_phase", self.push_phase)
        if self.slope_holdout_deg and (len(self.slope_holdout_deg) != 3
                                       or not self.slope_holdout_deg[2] > 0.0):
            raise ValueError(f"EpisodeConditions.slope_holdout_deg must be [] or [γ1, γ2, r] "
                             f"with r > 0, got {self.slope_holdout_deg}")
        if not self.push_phase or not 0.0 <= self.push_phase[0] <= self.push_phase[1] <= 1.0:
            raise ValueError(f"EpisodeConditions.push_phase must be [lo, hi] within [0, 1], "
                             f"got {self.push_phase}")
        bad = [d for d in self.push_directions if d not in ("sagittal", "lateral")]
        if not self.push_directions or bad:
            raise ValueError(f"EpisodeConditions.push_directions must name sagittal and/or "
                             f"lateral, got {self.push_directions}")
        if len(self.push_steps) != 2 or not 0 <= self.push_steps[0] <= self.push_steps[1]:
            raise ValueError(f"EpisodeConditions.push_steps must be [first, last], got "
                             f"{self.push_steps}")

    @property
    def random(self) -> bool:
        """Any condition drawn per episode."""
        return bool(self.slope_x_deg or self.slope_y_deg or self.push_impulse
                    or self.model_mass_scale or self.sensor_noise)


@dataclass
class RewardConfig:
    """r per env step = alive − w_zmp · mean over its control steps of (|e_zmp| / zmp_scale)²
    − w_action · |a|² / 6, and − fall_penalty on the step that falls (e_zmp: the measured ZMP
    − 0_zmp, the ``zmp_err`` of metrics.csv)."""

    alive: float = 1.0
    """Reward per env step standing, 1."""
    w_zmp: float = 0.5
    """Weight of the squared ZMP error, 1. With w_zmp · zmp_clip < alive every env step
    standing pays, so no policy gains by ending the walk (with the earlier 1.0, 0.03 m and 4.0,
    21 % of the env steps of ``hybrid``'s slope_walk had a negative reward, measured)."""
    zmp_scale: float = 0.05
    """ZMP error that costs w_zmp, m."""
    zmp_clip: float = 1.6
    """Bound on (|e_zmp| / zmp_scale)² per control step, 1 (1.6: 63 mm)."""
    w_action: float = 0.05
    """Weight of the squared action, 1."""
    fall_penalty: float = 20.0
    """Subtracted on a fall (or a diverged state), 1 (the rewards of the walk's remaining env
    steps are lost too).

    The reward must not pay for ending the walk: ``__post_init__`` checks w_zmp · zmp_clip +
    w_action < alive."""

    def __post_init__(self) -> None:
        if not self.w_zmp * self.zmp_clip + self.w_action < self.alive:
            raise ValueError(f"RewardConfig: w_zmp · zmp_clip + w_action = "
                             f"{self.w_zmp * self.zmp_clip + self.w_action:g} must be < alive = "
                             f"{self.alive:g} (else a step standing can cost more than a fall "
                             "saves)")


@dataclass
class EnvConfig:
    """The Gymnasium env of the walk (:class:`bipedrl.envs.biped_walk.BipedWalkEnv`)."""

    conditions: EpisodeConditions = field(default_factory=EpisodeConditions)
    """Episode conditions (all empty: the experiment's own every episode)."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """The reward."""
