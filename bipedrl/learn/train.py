"""``bipedrl train``: a residual policy trained with stable-baselines3 on the Gymnasium env.

    bipedrl train experiment=train_residual algo=ppo seed=0 total_steps=200000

The run folder (``runs/train_residual/<timestamp>/``, Hydra's) holds

* ``policy.zip`` — the trained policy (stable-baselines3; ``controller.residual.load=`` of the
  ``hybrid_residual`` mix evaluates its actor in numpy), ``checkpoints/`` every
  ``train.checkpoint_every`` env steps;
* ``tb/`` — TensorBoard logs (SB3's losses, ``rollout/ep_rew_mean``, and ``eval/return``,
  ``eval/zmp_err_rms``);
* ``learning.csv`` — one row per evaluation (:data:`LEARNING_CURVE_COLUMNS`): env steps, the
  mean return and ZMP error RMS of ``train.eval_episodes`` deterministic episodes on fixed
  draws of the conditions (seeds ``train.eval_seed`` + i), the fraction that fell, wall time;
* ``summary.csv`` — one row: the last evaluation and the training's wall time;
* ``figures/residual_learning_curve.png`` (:mod:`bipedrl.report.residual_curves`).

``algo=garic`` (:func:`train_garic`) puts the paper's learner on the same footing: the same
env episodes (the same conditions drawn from the same seed), the residual's action held at
zero (the ``hybrid`` controller itself), P2's GARIC learner kept from episode to episode;
evaluated frozen (no exploration, no weight change) on the same fixed draws; ``policy.pt``
(its state) in place of ``policy.zip``. Its curve and a policy's sit on one plot.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from bipedrl.config import Config
from bipedrl.control.residual import ACTION_NAMES
from bipedrl.errors import ConfigError

log = logging.getLogger("bipedrl")

LEARNING_CURVE_COLUMNS = ["env_steps", "return_mean", "return_std", "zmp_err_rms",
                          "zmp_err_rms_std", "fell_fraction", "episode_steps_mean", "wall_s"]
"""learning.csv of ``bipedrl train``: env steps (count), return (1), ZMP error RMS over the
episode's control steps (m, |e| of metrics.csv's zmp_err_x, zmp_err_y), fraction of episodes
that fell, env steps per episode, wall time since the start (s)."""


def evaluate(policy, env, episodes: int, seed: int) -> dict:
    """``episodes`` episodes of ``policy(obs) -> action`` on ``env`` with reset seeds
    ``seed`` + i: mean / std of the return and of the ZMP error RMS (m), fraction fallen."""
    returns, rms, fell, steps = [], [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, sq, n, k = 0.0, 0.0, 0, 0
        while True:
            obs, r, term, trunc, info = env.step(policy(obs))
            total += r
            sq += info["zmp_err_sq_sum"]
            n += info["zmp_err_n"]
            k += 1
            if term or trunc:
                break
        returns.append(total)
        rms.append(math.sqrt(sq / n) if n else math.nan)
        fell.append(bool(term))
        steps.append(k)
    return {"return_mean": float(np.mean(returns)), "return_std": float(np.std(returns)),
            "zmp_err_rms": float(np.mean(rms)), "zmp_err_rms_std": float(np.std(rms)),
            "fell_fraction": float(np.mean(fell)), "episode_steps_mean": float(np.mean(steps))}


def make_model(cfg: Config, env, out: Path):
    """The stable-baselines3 model of ``cfg.algo`` on ``env``, logging to ``out/tb``."""
    from stable_baselines3 import PPO, SAC

    a = cfg.algo
    common: dict[str, Any] = {
        "learning_rate": a.learning_rate, "gamma": a.gamma, "batch_size": a.batch_size,
        "seed": cfg.seed, "verbose": 0, "tensorboard_log": str(out / "tb"), "device": "cpu"}
    if a.name == "ppo":
        return PPO("MlpPolicy", env, n_steps=a.n_steps, n_epochs=a.n_epochs,
                   gae_lambda=a.gae_lambda, clip_range=a.clip_range, ent_coef=a.ent_coef,
                   policy_kwargs={"net_arch": list(a.net_arch), "log_std_init": a.log_std_init},
                   **common)
    return SAC("MlpPolicy", env, buffer_size=a.buffer_size, learning_starts=a.learning_starts,
               policy_kwargs={"net_arch": list(a.net_arch)}, **common)


class _Curve:
    """learning.csv as it grows: one row per evaluation, the file rewritten each time (an
    interrupted training keeps its curve so far)."""

    def __init__(self, out: Path, t0: float):
        self.out, self.t0 = out, t0
        self.rows: list[dict] = []

    def add(self, steps: int, stats: dict) -> dict:
        row = {"env_steps": steps, **stats, "wall_s": time.perf_counter() - self.t0}
        self.rows.append(row)
        pd.DataFrame(self.rows, columns=LEARNING_CURVE_COLUMNS).to_csv(
            self.out / "learning.csv", index=False)
        log.info("%d env steps: return %.1f ± %.1f, ZMP error RMS %.1f mm, fell %.0f %%",
                 steps, row["return_mean"], row["return_std"], 1e3 * row["zmp_err_rms"],
                 100 * row["fell_fraction"])
        return row


def _finish(cfg: Config, out: Path, curve: _Curve, total_steps: int, t0: float) -> dict:
    """The learning-curve figure and summary.csv (the last evaluation, the first one's
    return and ZMP error, the training's wall time); returns the summary row."""
    from bipedrl.report.residual_curves import residual_learning_figure

    first, last = curve.rows[0], curve.rows[-1]
    summary = {"experiment": cfg.name, "algo": cfg.algo.name, "seed": cfg.seed,
               "total_steps": total_steps, **{k: last[k] for k in LEARNING_CURVE_COLUMNS
                                              if k not in ("env_steps",)},
               "return_first": first["return_mean"], "zmp_err_rms_first": first["zmp_err_rms"],
               "wall_time_s": time.perf_counter() - t0}
    pd.DataFrame([summary]).to_csv(out / "summary.csv", index=False)
    residual_learning_figure([out], out / "figures" / "residual_learning_curve.png")
    return summary


def _bar(cfg: Config):
    if not cfg.train.progress:
        return None
    from tqdm import tqdm

    return tqdm(total=cfg.train.total_steps, unit="step", desc=f"train {cfg.algo.name}")


def train(cfg: Config, out: str | Path) -> dict:
    """Train ``cfg.algo`` on the env of ``cfg`` into ``out``; returns the summary row."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.algo.name == "garic":
        return train_garic(cfg, out)
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
    from stable_baselines3.common.monitor import Monitor

    from bipedrl.envs.biped_walk import BipedWalkEnv

    torch.set_num_threads(1)  # a 2-core machine shared: the simulation is the work
    t0 = time.perf_counter()
    tc = cfg.train
    env = Monitor(BipedWalkEnv(config=cfg))
    eval_env = BipedWalkEnv(config=cfg)
    model = make_model(cfg, env, out)
    curve = _Curve(out, t0)

    def policy(obs):
        return model.predict(obs, deterministic=True)[0]

    def evaluation(steps: int) -> None:
        row = curve.add(steps, evaluate(policy, eval_env, tc.eval_episodes, tc.eval_seed))
        model.logger.record("eval/return", row["return_mean"])
        model.logger.record("eval/zmp_err_rms", row["zmp_err_rms"])
        model.logger.record("eval/fell_fraction", row["fell_fraction"])

    class Progress(BaseCallback):
        """tqdm bar and the evaluations every ``eval_every`` env steps."""

        def _on_training_start(self) -> None:
            self.bar = _bar(cfg)
            self.next_eval = tc.eval_every

        def _on_step(self) -> bool:
            if self.bar is not None:
                self.bar.update(1)
            if self.num_timesteps >= self.next_eval:
                self.next_eval += tc.eval_every
                evaluation(self.num_timesteps)
            return True

        def _on_training_end(self) -> None:
            if self.bar is not None:
                self.bar.close()

    callbacks: list = [Progress()]
    if tc.checkpoint_every > 0:
        callbacks.append(CheckpointCallback(tc.checkpoint_every, str(out / "checkpoints"),
                                            name_prefix=f"residual_{cfg.algo.name}"))
    model.set_logger(_logger(out))
    evaluation(0)
    model.learn(total_timesteps=tc.total_steps, callback=CallbackList(callbacks),
                progress_bar=False)
    if curve.rows[-1]["env_steps"] != model.num_timesteps:
        evaluation(model.num_timesteps)
    model.save(out / "policy.zip")
    env.close()
    eval_env.close()
    return _finish(cfg, out, curve, model.num_timesteps, t0)


def train_garic(cfg: Config, out: Path) -> dict:
    """GARIC over the env's episodes (module docstring): ``train.total_steps`` env steps of
    zero residual action, the learner carried from episode to episode; evaluated frozen every
    ``train.eval_every`` env steps (at the end of the episode that crosses it: the learner's
    state is the episode's end's); ``policy.pt`` its last state, ``checkpoints/`` every
    ``train.checkpoint_every``."""
    import dataclasses

    from bipedrl.envs.biped_walk import BipedWalkEnv
    from bipedrl.recording.policyfile import write_state_dict

    comp = cfg.controller.compensator
    if comp.kind != "garic" or not comp.learn:
        raise ConfigError("algo=garic trains the controller's own P2 learner: it needs "
                          "controller.compensator.kind=garic with learn=true (the hybrid mix)")
    t0 = time.perf_counter()
    tc = cfg.train
    env = BipedWalkEnv(config=cfg, carry_learner=True)
    frozen = dataclasses.replace(cfg, controller=dataclasses.replace(
        cfg.controller, compensator=dataclasses.replace(comp, learn=False)))
    eval_env = BipedWalkEnv(config=frozen)
    zero = np.zeros(len(ACTION_NAMES), np.float32)
    curve = _Curve(out, t0)

    def evaluation(steps: int) -> None:
        eval_env.learner_state = env.learner_state
        curve.add(steps, evaluate(lambda obs: zero, eval_env, tc.eval_episodes, tc.eval_seed))

    bar = _bar(cfg)
    evaluation(0)
    steps, episode = 0, 0
    next_eval, next_checkpoint = tc.eval_every, tc.checkpoint_every
    try:
        while steps < tc.total_steps:
            env.reset(seed=cfg.seed if episode == 0 else None)  # then the env's own generator
            episode += 1
            done = False
            while not done:
                _, _, term, trunc, _ = env.step(zero)
                done = term or trunc
                steps += 1
                if bar is not None:
                    bar.update(1)
            if steps >= next_eval or steps >= tc.total_steps:
                while next_eval <= steps:  # the next multiple of eval_every past this episode
                    next_eval += tc.eval_every
                evaluation(steps)
            if tc.checkpoint_every > 0 and steps >= next_checkpoint:
                next_checkpoint += tc.checkpoint_every
                (out / "checkpoints").mkdir(exist_ok=True)
                write_state_dict(out / "checkpoints" / f"garic_{steps}_steps.pt",
                                 env.learner_state or {})
    finally:
        if bar is not None:
            bar.close()
        if env.learner_state is not None:  # whatever ended the training: the state so far
            write_state_dict(out / "policy.pt", env.learner_state)
        env.close()
        eval_env.close()
    log.info("GARIC: %d episodes, %d env steps", episode, steps)
    return _finish(cfg, out, curve, steps, t0)


def _logger(out: Path):
    """SB3's logger: TensorBoard under ``out/tb`` and a CSV of its records (progress.csv)."""
    from stable_baselines3.common.logger import configure

    return configure(str(out / "tb"), ["tensorboard", "csv"])
