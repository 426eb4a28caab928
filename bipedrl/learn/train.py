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


def train(cfg: Config, out: str | Path) -> dict:
    """Train ``cfg.algo`` on the env of ``cfg`` into ``out``; returns the summary row."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
    from stable_baselines3.common.monitor import Monitor

    from bipedrl.envs.biped_walk import BipedWalkEnv

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)  # a 2-core machine shared: the simulation is the work
    t0 = time.perf_counter()
    tc = cfg.train
    env = Monitor(BipedWalkEnv(config=cfg))
    eval_env = BipedWalkEnv(config=cfg)
    model = make_model(cfg, env, out)
    curve: list[dict] = []

    def policy(obs):
        return model.predict(obs, deterministic=True)[0]

    def evaluation(steps: int) -> None:
        row = {"env_steps": steps, **evaluate(policy, eval_env, tc.eval_episodes, tc.eval_seed),
               "wall_s": time.perf_counter() - t0}
        curve.append(row)
        pd.DataFrame(curve, columns=LEARNING_CURVE_COLUMNS).to_csv(out / "learning.csv",
                                                                   index=False)
        model.logger.record("eval/return", row["return_mean"])
        model.logger.record("eval/zmp_err_rms", row["zmp_err_rms"])
        model.logger.record("eval/fell_fraction", row["fell_fraction"])
        log.info("%d env steps: return %.1f ± %.1f, ZMP error RMS %.1f mm, fell %.0f %%",
                 steps, row["return_mean"], row["return_std"], 1e3 * row["zmp_err_rms"],
                 100 * row["fell_fraction"])

    class Progress(BaseCallback):
        """tqdm bar and the evaluations every ``eval_every`` env steps."""

        def _on_training_start(self) -> None:
            self.bar = None
            if tc.progress:
                from tqdm import tqdm

                self.bar = tqdm(total=tc.total_steps, unit="step", desc=f"train {cfg.algo.name}")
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
    if not curve or curve[-1]["env_steps"] != model.num_timesteps:
        evaluation(model.num_timesteps)
    model.save(out / "policy.zip")
    from bipedrl.report.residual_curves import residual_learning_figure

    residual_learning_figure([out], out / "figures" / "residual_learning_curve.png")
    env.close()
    eval_env.close()
    last = curve[-1]
    summary = {"experiment": cfg.name, "algo": cfg.algo.name, "seed": cfg.seed,
               "total_steps": model.num_timesteps, **{k: last[k] for k in LEARNING_CURVE_COLUMNS
                                                      if k not in ("env_steps",)},
               "return_first": curve[0]["return_mean"],
               "zmp_err_rms_first": curve[0]["zmp_err_rms"],
               "wall_time_s": time.perf_counter() - t0}
    pd.DataFrame([summary]).to_csv(out / "summary.csv", index=False)
    return summary


def _logger(out: Path):
    """SB3's logger: TensorBoard under ``out/tb`` and a CSV of its records (progress.csv)."""
    from stable_baselines3.common.logger import configure

    return configure(str(out / "tb"), ["tensorboard", "csv"])
