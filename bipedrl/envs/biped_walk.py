"""The biped's walk as a Gymnasium env over THE loop (:mod:`bipedrl.experiment.loop`).

``gymnasium.make("bipedrl/BipedWalk-v0")`` is ``bipedrl run experiment=slope_walk
controller=hybrid`` one env step at a time: the same config composition
(:func:`bipedrl.config.compose`), the same :func:`~bipedrl.experiment.build.build`, the same
:class:`~bipedrl.experiment.run.BipedAgent` (support detection, saturation, pushes, fall
check) stepped by the same :class:`~bipedrl.experiment.loop.Loop` (:meth:`~Loop.advance`).
Keyword arguments: ``experiment``, ``overrides`` (Hydra overrides, e.g.
``["terrain.slope_x_deg=1"]``), ``record_dir`` (write metrics.csv / summary.csv of the
episodes there, as ``bipedrl run`` does).

* **Step**: one env step = ``controller.residual.period`` control steps (20 at dt = 1 ms: a
  50 Hz policy); the action is held over them.
* **Action** (6,) ∈ [−1, 1]: the residual of :mod:`bipedrl.control.residual`
  (:data:`~bipedrl.control.residual.ACTION_NAMES`: offsets of q_ref's desired ZMP p_d, ±
  ``pd_max`` m, and of the four ankle references, ± ``ankle_max`` rad, low-passed). Zero
  action is ``hybrid`` to the bit (tests/test_envs.py compares metrics.csv).
* **Observation** (32,): :data:`~bipedrl.control.residual.OBS_NAMES`, from State and q_ref
  only (:func:`~bipedrl.control.residual.observe`), taken at the last control step of each
  env step. :meth:`reset` runs the first env step with zero action (the robot stands) to have
  one.
* **Reward**: :class:`~bipedrl.rl_settings.RewardConfig` (alive bonus − squared ZMP error
  of metrics.csv's ``zmp_err`` − squared action; − ``fall_penalty`` on a fall).
* **Termination**: the loop's fall check (trunk tilt, pelvis height, a non-foot contact) or a
  non-finite state. **Truncation**: the end of the walk (the gait's length, or ``duration``).
* **Episodes**: each :meth:`reset` builds the run anew from the config with the conditions
  of ``env.conditions`` drawn from the env's generator (slopes, one push, model mass error,
  sensor noise, and the run's seed; slopes within ``slope_holdout_deg`` of a held-out one
  drawn again); without ranges, the experiment itself every episode.
  Same seed → same episode.
* **P2's learner across episodes** (``carry_learner=True``, for GARIC's curve beside a
  policy's, ``bipedrl train algo=garic``): each episode's end keeps the learner's state in
  :attr:`learner_state`, each reset loads it into the new controller, so the learning persists
  as it does over ``bipedrl run``'s episodes. :attr:`learner_state` set by hand (and
  ``carry_learner`` off) evaluates a learner's state on fresh episodes.
"""

from __future__ import annotations

import dataclasses
import math
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from bipedrl.config import Config, compose
from bipedrl.control.residual import ACTION_NAMES, OBS_CLIP, OBS_NAMES, Residual
from bipedrl.errors import ConfigError


class _NoWriter:
    """The recorder's place when nothing is recorded: rows are dropped."""

    def rows(self, batch: np.ndarray) -> None:
        pass


def episode_config(cfg: Config, rng: np.random.Generator) -> Config:
    """``cfg`` with the conditions of ``cfg.env.conditions`` drawn from ``rng`` (``cfg`` itself
    when no range is set)."""
    c = cfg.env.conditions
    if not c.random:
        return cfg

    def draw(r: list[float], default: float) -> float:
        return float(rng.uniform(r[0], r[1])) if r else default

    gx, gy = draw(c.slope_x_deg, cfg.terrain.slope_x_deg), draw(c.slope_y_deg,
                                                                 cfg.terrain.slope_y_deg)
    hold, tries = c.slope_holdout_deg, 0
    while hold and math.hypot(gx - hold[0], gy - hold[1]) < hold[2]:  # held out: draw again
        tries += 1
        if tries > 1000:
            raise ConfigError(f"env.conditions.slope_holdout_deg={hold} holds out (nearly) "
                              "the whole slope range")
        gx, gy = draw(c.slope_x_deg, gx), draw(c.slope_y_deg, gy)
    terrain = dataclasses.replace(cfg.terrain, slope_x_deg=gx, slope_y_deg=gy)
    robot = dataclasses.replace(cfg.robot, model_mass_scale=draw(c.model_mass_scale,
                                                                 cfg.robot.model_mass_scale))
    contact = dataclasses.replace(cfg.contact, sensor_noise=draw(c.sensor_noise,
                                                                 cfg.contact.sensor_noise))
    dist = cfg.disturbance
    if c.push_impulse:
        push = dataclasses.replace(
            dist.test_push, impulse=float(rng.uniform(c.push_impulse[0], c.push_impulse[1])
                          * rng.choice([-1, 1])),
            direction=str(rng.choice(list(c.push_directions))),
            phase=float(rng.uniform(c.push_phase[0], c.push_phase[1])),
            step=int(rng.integers(c.push_steps[0], c.push_steps[1] + 1)))
        dist = dataclasses.replace(dist, test_push=push)
    return dataclasses.replace(cfg, terrain=terrain, robot=robot, contact=contact,
                               disturbance=dist, seed=int(rng.integers(2**31)))


class BipedWalkEnv(gym.Env):
    """The walk as an env (module docstring)."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, experiment: str = "slope_walk", overrides: list[str] | tuple = (),
                 record_dir: str | Path | None = None, config: Config | None = None,
                 carry_learner: bool = False):
        if config is None:
            ov = [f"experiment={experiment}", *overrides]
            if not any(o.split("=")[0] == "controller" for o in overrides):
                ov.insert(1, "controller=hybrid")
            config = compose(ov)
        self.cfg = config
        c = config.controller
        if not c.qref or config.gait.kind != "walk":
            raise ConfigError("the env needs a walk under a q_ref controller (e.g. "
                              "controller=hybrid, experiment=slope_walk)")
        if c.residual.load:
            raise ConfigError("the env sets the residual's action itself: leave "
                              "controller.residual.load empty")
        if carry_learner and c.compensator.kind == "none":
            raise ConfigError("carry_learner needs a controller with a P2 learner "
                              "(controller.compensator.kind=garic or pi)")
        self.carry_learner = carry_learner
        self.learner_state: Mapping[str, object] | None = None
        """P2's learner state each reset loads (module docstring); None: a fresh learner."""
        self.period = c.residual.period
        self.dt = config.dt
        self.observation_space = gym.spaces.Box(-OBS_CLIP, OBS_CLIP, (len(OBS_NAMES),),
                                                np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(ACTION_NAMES),), np.float32)
        self.record_dir = None if record_dir is None else Path(record_dir)
        # the plant's generated URDF goes to the run folder, or (not recording) to a folder of
        # the env's own, removed with it (not the working directory)
        self._scratch = tempfile.TemporaryDirectory(prefix="bipedrl_env_")
        self.out = Path(self._scratch.name) if self.record_dir is None else self.record_dir
        self._writer: Any = None
        self._built: Any = None
        self._ep = -1
        self._meta: dict = {}
        self._done = True
        self._obs = np.zeros(len(OBS_NAMES), np.float32)

    # --- one episode ----------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        from bipedrl.experiment.build import build
        from bipedrl.experiment.loop import Loop
        from bipedrl.experiment.run import BipedAgent
        from bipedrl.gait.reference import GaitReference

        self._close_episode()
        self._ep += 1
        cfg = self.episode_cfg = episode_config(self.cfg, self.np_random)
        out = self.out
        b = self._built = build(cfg, out)
        if self.learner_state is not None:
            if b.controller.P2 is None:
                raise ConfigError("learner_state is set but this controller has no P2 learner")
            b.controller.P2.learner.load_state_dict(self.learner_state)
        if self.record_dir is not None and self._writer is None:
            from bipedrl.experiment.run import open_writer

            self._writer = open_writer(cfg, out, b)
        assert isinstance(b.reference, GaitReference)
        self._residual = Residual(cfg.controller.residual, b.reference.gait, cfg.dt)
        b.controller.residual = self._residual
        writer: Any = self._writer if self._writer is not None else _NoWriter()
        self._agent = BipedAgent(b, writer)
        self._loop = Loop(b.plant, self._agent)
        n = self.n = int(round((cfg.duration or b.reference.duration) / cfg.dt))
        b.reset()
        b.controller.reset_episode()
        self._agent.begin(self._ep, n)
        self._loop.start(n)
        self._done = False
        obs, _, terminated, truncated, info = self._advance(np.zeros(len(ACTION_NAMES)))
        if terminated or truncated:  # an episode shorter than one env step: nothing to learn
            raise ConfigError(f"the episode ended within its first env step ({info})")
        return obs, {"t": info["t"]}

    def step(self, action):
        if self._done:
            raise RuntimeError("step() after the episode ended: call reset()")
        return self._advance(np.asarray(action, float))

    def _advance(self, action: np.ndarray):
        from bipedrl.experiment.loop import Diverged
        from bipedrl.recording.balance import derive_balance
        from bipedrl.recording.columns import COL

        cfg, rc = self.episode_cfg, self.cfg.env.reward
        self._residual.set_action(action)
        k0 = self._loop.next_step
        diverged = False
        try:
            done = self._loop.advance(self.period)
        except Diverged:
            done = diverged = True
        end = self._loop.end
        if diverged:  # the cut step is not recorded
            k1 = self._loop.last_step
        else:
            k1 = end.steps if end is not None else k0 + self.period
        rows = self._agent.rows[k0:k1].copy()
        derive_balance(rows, cfg.balance.z1_margin, cfg.balance.zmp_error_limit)
        e = np.hypot(rows[:, COL["zmp_err_x"]], rows[:, COL["zmp_err_y"]])
        e = e[np.isfinite(e)]
        cost = float(np.mean(np.minimum((e / rc.zmp_scale) ** 2, rc.zmp_clip))) if len(e) \
            else 0.0
        a = np.clip(action, -1.0, 1.0)
        reward = rc.alive - rc.w_zmp * cost - rc.w_action * float(a @ a) / len(a)
        fell = diverged or (end is not None and end.status == "fell")
        if fell:
            reward -= rc.fall_penalty
        if self._residual.obs is not None:
            self._obs = self._residual.obs.astype(np.float32)
        t = float(rows[-1, COL["t"]]) if len(rows) else math.nan
        info: dict[str, Any] = {"t": t, "zmp_err_mean": float(np.mean(e)) if len(e) else math.nan,
                "zmp_err_sq_sum": float(np.sum(e ** 2)), "zmp_err_n": int(len(e))}
        if done:
            self._done = True
            info["status"] = "diverged" if diverged or end is None else end.status
            self._close_episode(diverged)
        return self._obs.copy(), float(reward), bool(fell), bool(done and not fell), info

    def _close_episode(self, diverged: bool = False) -> None:
        """The episode's end for the controller (the learner closes its last interval), the
        recorder's rows of the steps that ran, the plant released."""
        b = self._built
        if b is None:
            return
        from bipedrl.experiment.loop import EpisodeEnd

        if diverged:  # the loop flushed the rows before the cut step
            end = EpisodeEnd("diverged", math.nan, self._loop.last_step, math.nan)
        elif self._done:
            end = self._loop.finish()
        else:  # reset before the episode's end: the steps that ran
            self._agent.flush(self._loop.next_step)
            end = EpisodeEnd("interrupted", math.nan, self._loop.next_step, math.nan)
        b.controller.end_episode(end.status == "fell")
        if self.carry_learner and b.controller.P2 is not None:
            self.learner_state = b.controller.P2.learner.state_dict()
        if self._writer is not None:
            from bipedrl.experiment.run import _meta

            self._meta = _meta(self.episode_cfg, b, end, math.nan)
        b.plant.close()
        self._built = None

    def close(self) -> None:
        self._close_episode()
        if self._writer is not None:
            self._writer.close(self._meta)
            self._writer = None

    def summary(self) -> dict | None:
        """The recorded run's summary row (``record_dir``, after :meth:`close`)."""
        if self.record_dir is None or not (self.record_dir / "summary.csv").is_file():
            return None
        import pandas as pd

        return pd.read_csv(self.record_dir / "summary.csv").iloc[0].to_dict()
