"""The Gymnasium env over THE loop and the residual on q_ref (issue 28).

Invariants: Gymnasium's own env checker; random actions raise nothing; zero action is
``hybrid`` to the byte (metrics.csv of the env's recorded episode against ``bipedrl run``'s);
same seed → same episode; the numpy actor is the SB3 actor; the residual's compiled step is
its numpy form; a zero policy under ``hybrid_residual`` is ``hybrid``; ``bipedrl train``
leaves its run folder (a few thousand steps: the machinery, not the result).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("stable_baselines3")

import bipedrl.envs  # noqa: E402,F401  (registers bipedrl/BipedWalk-v0)
from bipedrl.config import compose  # noqa: E402
from bipedrl.control.residual import (  # noqa: E402
    ACTION_NAMES,
    OBS_NAMES,
    OBS_SCALES,
    _offsets_kernel,
)
from bipedrl.envs.biped_walk import BipedWalkEnv, episode_config  # noqa: E402
from bipedrl.errors import ConfigError  # noqa: E402

SHORT = ["duration=2.5", "recording.mcap=false"]
RANDOM = ["env.conditions.slope_x_deg=[-2,2]", "env.conditions.slope_y_deg=[-1,1]",
          "env.conditions.push_impulse=[0,10]", "env.conditions.push_steps=[0,1]",
          "env.conditions.model_mass_scale=[0.95,1.05]", "env.conditions.sensor_noise=[0,2]"]


def test_registered_default_is_the_slope_walk_under_hybrid() -> None:
    env = gym.make("bipedrl/BipedWalk-v0")
    cfg = env.unwrapped.cfg
    assert (cfg.name, cfg.controller.name) == ("slope_walk", "hybrid")
    assert env.observation_space.shape == (len(OBS_NAMES),) == OBS_SCALES.shape
    assert env.action_space.shape == (len(ACTION_NAMES),)
    env.close()


def test_check_env() -> None:
    from gymnasium.utils.env_checker import check_env

    env = BipedWalkEnv(overrides=[*SHORT, *RANDOM])
    check_env(env, skip_render_check=True)
    env.close()


def test_random_actions_raise_nothing() -> None:
    env = BipedWalkEnv(overrides=[*SHORT, *RANDOM])
    obs, _ = env.reset(seed=3)
    env.action_space.seed(3)
    episodes, falls = 0, 0
    for _ in range(1000):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and np.isfinite(r)
        if term or trunc:
            episodes += 1
            falls += term
            assert info["status"] in ("fell", "diverged") if term else info["status"] == \
                "completed"
            obs, _ = env.reset()
    env.close()
    assert episodes >= 1


def _episode(env: BipedWalkEnv, seed: int, actions: np.ndarray):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out.append(np.append(obs, r))
        if term or trunc:
            break
    return np.concatenate(out), env.episode_cfg


def test_same_seed_same_episode() -> None:
    env = BipedWalkEnv(overrides=[*SHORT, *RANDOM])
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (40, len(ACTION_NAMES)))
    a, cfg_a = _episode(env, 11, actions)
    b, cfg_b = _episode(env, 11, actions)
    c, cfg_c = _episode(env, 12, actions)
    env.close()
    assert cfg_a == cfg_b and np.array_equal(a, b)
    assert cfg_c.terrain.slope_x_deg != cfg_a.terrain.slope_x_deg
    assert not np.array_equal(a[: len(c)], c[: len(a)])


def test_push_conditions_are_drawn_from_their_ranges() -> None:
    cfg = compose(["experiment=train_residual", "env.conditions.push_impulse=[8,16]",
                   "env.conditions.push_directions=[sagittal]",
                   "env.conditions.push_phase=[0.25,0.5]"])
    rng = np.random.default_rng(0)
    pushes = [episode_config(cfg, rng).disturbance.test_push for _ in range(40)]
    assert {p.direction for p in pushes} == {"sagittal"}
    assert all(0.25 <= p.phase <= 0.5 and 8.0 <= abs(p.impulse) <= 16.0 for p in pushes)
    assert {np.sign(p.impulse) for p in pushes} == {-1.0, 1.0}
    both = compose(["experiment=train_residual",
                    "env.conditions.push_directions=[sagittal,lateral]"])
    assert {episode_config(both, rng).disturbance.test_push.direction
            for _ in range(40)} == {"sagittal", "lateral"}
    for bad in ("env.conditions.push_directions=[up]", "env.conditions.push_phase=[0.5,1.5]"):
        with pytest.raises(ConfigError):
            compose(["experiment=train_residual", bad])


def test_held_out_slopes_are_never_drawn_and_the_rest_as_before() -> None:
    """``slope_holdout_deg``: no draw within r of the held-out slope; without it the draws are
    those of the plain ranges (the same generator, the same order)."""
    ranges = ["experiment=train_residual_slopes"]
    cfg = compose(ranges)
    hx, hy, r = cfg.env.conditions.slope_holdout_deg
    rng = np.random.default_rng(0)
    slopes = np.array([[t.slope_x_deg, t.slope_y_deg] for t in
                       (episode_config(cfg, rng).terrain for _ in range(500))])
    assert np.hypot(slopes[:, 0] - hx, slopes[:, 1] - hy).min() >= r
    assert slopes.min(axis=0) == pytest.approx([-4, -3], abs=0.1)
    assert slopes.max(axis=0) == pytest.approx([4, 3], abs=0.1)
    plain = compose([*ranges, "env.conditions.slope_holdout_deg=[]"])
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    for _ in range(20):
        ca, cb = episode_config(cfg, a), episode_config(plain, b)
        if np.hypot(cb.terrain.slope_x_deg - hx, cb.terrain.slope_y_deg - hy) < r:
            break  # a held-out draw: the two generators part here
        assert ca == cb
    with pytest.raises(ConfigError):  # the whole range held out
        episode_config(compose([*ranges, "env.conditions.slope_holdout_deg=[0,0,20]"]), a)
    with pytest.raises(ConfigError):
        compose([*ranges, "env.conditions.slope_holdout_deg=[3,2]"])


def test_the_observed_ground_is_the_slope() -> None:
    """The ground normal q_ref latched at the start (the feet flat on the slope) is the
    slope's: (−sin γ1, −cos γ1 sin γ2) in world x, y (ground_rotation's third column)."""
    from bipedrl.robot.frames import ground_rotation

    i = OBS_NAMES.index("ground_normal_x")
    for g1, g2 in ((3.0, 2.0), (-2.0, 1.0)):
        env = BipedWalkEnv(overrides=[*SHORT, f"terrain.slope_x_deg={g1}",
                                      f"terrain.slope_y_deg={g2}"])
        obs, _ = env.reset(seed=0)
        env.close()
        n = ground_rotation(g1, g2)[:, 2]
        np.testing.assert_allclose(obs[i:i + 2] * OBS_SCALES[i:i + 2], n[:2], atol=2e-3)


def test_an_older_policy_reads_its_first_entries() -> None:
    """The shipped policy was trained on the first 30 entries: it reads those of today's
    observation (entries are only appended), the same action as on them alone."""
    from bipedrl.control.residual import NumpyPolicy, policy_path

    pol = NumpyPolicy.load(policy_path("residual_ppo"))
    assert pol.n_in == 30 < len(OBS_NAMES)
    X = np.random.default_rng(1).normal(0.0, 1.0, (10, len(OBS_NAMES)))
    for x in X:
        short = x[:30]
        np.testing.assert_array_equal(pol(x), pol(short))
    assert np.abs([pol(x) for x in X]).max() > 0.0


def test_a_reward_that_pays_for_falling_is_refused() -> None:
    """Every env step standing must earn more than it can cost (w_zmp · zmp_clip + w_action <
    alive), else ending the walk early pays."""
    r = compose(["experiment=train_residual"]).env.reward
    assert r.w_zmp * r.zmp_clip + r.w_action < r.alive
    with pytest.raises(ConfigError):
        compose(["experiment=train_residual", "env.reward.w_zmp=1", "env.reward.zmp_clip=4"])


def test_zero_action_is_hybrid_to_the_byte(tmp_path: Path) -> None:
    """slope_walk under hybrid: the env's recorded zero-action episode writes the same
    metrics.csv as ``bipedrl run``."""
    from bipedrl.experiment.run import run

    cfg = compose(["experiment=slope_walk", "controller=hybrid", "recording.mcap=false",
                   "recording.progress=off"])
    run(cfg, tmp_path / "run", in_process_writer=True)
    env = BipedWalkEnv(config=cfg, record_dir=tmp_path / "env")
    env.reset(seed=0)
    steps = 1
    while True:
        _, _, term, trunc, info = env.step(np.zeros(len(ACTION_NAMES)))
        steps += 1
        if term or trunc:
            break
    env.close()
    assert info["status"] == "completed" and not term
    assert steps == int(np.ceil(11651 / env.period))
    a = (tmp_path / "run" / "metrics.csv").read_bytes()
    b = (tmp_path / "env" / "metrics.csv").read_bytes()
    assert a == b
    sa = pd.read_csv(tmp_path / "run" / "summary.csv").iloc[0]
    sb = pd.read_csv(tmp_path / "env" / "summary.csv").iloc[0]
    for key in ("status", "zmp_err_rms_x", "zmp_err_rms_y", "zmp_err_max", "impact_peak_fz"):
        assert sa[key] == sb[key], key


def test_offsets_kernel_is_its_numpy_form() -> None:
    from reference_kernels import residual_offsets

    rng = np.random.default_rng(1)
    for _ in range(5):
        o, u = rng.normal(size=6), rng.normal(size=6)
        q0, dq0, pd0 = rng.normal(size=18), rng.normal(size=18), rng.normal(size=2)
        o1 = o.copy()
        q, qd, p_d = residual_offsets(o1, u, 0.05, 0.001, q0, dq0, pd0)
        o2, q2, qd2, p_d2 = o.copy(), q0.copy(), dq0.copy(), pd0.copy()  # in place
        _offsets_kernel(o2, u, 0.05, 0.001, q2, qd2, p_d2)
        for x, y in ((o1, o2), (q, q2), (qd, qd2), (p_d, p_d2)):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
        assert not np.array_equal(q2, q0) and not np.array_equal(p_d2, pd0)


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """``bipedrl train`` on a tiny budget (the machinery, not the result)."""
    from bipedrl.learn.train import train

    out = tmp_path_factory.mktemp("train")
    cfg = compose(["experiment=train_residual", "algo=ppo", "seed=0", "duration=2.2",
                   "train.total_steps=1024", "algo.n_steps=512", "algo.batch_size=64",
                   "algo.n_epochs=2", "train.eval_every=512", "train.eval_episodes=1",
                   "train.checkpoint_every=512", "train.progress=false"])
    train(cfg, out)
    return out


def test_train_leaves_its_run_folder(trained: Path) -> None:
    curve = pd.read_csv(trained / "learning.csv")
    assert list(curve["env_steps"]) == [0, 512, 1024]
    assert np.isfinite(curve["return_mean"]).all() and (curve["zmp_err_rms"] > 0).all()
    assert (trained / "policy.zip").is_file()
    assert list((trained / "checkpoints").glob("*.zip"))
    assert list((trained / "tb").rglob("events.out.tfevents*"))
    assert pd.read_csv(trained / "summary.csv").iloc[0]["total_steps"] == 1024


def test_report_draws_the_learning_curve(trained: Path, tmp_path: Path) -> None:
    """``bipedrl report`` on a train folder, and on a folder of seeds, draws the curve."""
    import shutil

    from bipedrl.report import make_report

    seeds = tmp_path / "seeds"
    for i in (0, 1):
        shutil.copytree(trained, seeds / f"s{i}", ignore=shutil.ignore_patterns("tb", "*.zip"))
    for folder in (trained, seeds):
        (fig,) = make_report(folder)
        assert fig == folder / "figures" / "residual_learning_curve.png"
        assert fig.stat().st_size > 1000


@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_numpy_actor_is_the_sb3_actor(algo: str, tmp_path: Path) -> None:
    from bipedrl.control.residual import NumpyPolicy
    from bipedrl.learn.train import make_model

    cfg = compose(["experiment=train_residual", f"algo={algo}"])
    env = BipedWalkEnv(config=cfg)
    model = make_model(cfg, env, tmp_path)
    with np.errstate(all="ignore"):
        for p in model.policy.parameters():  # weights away from SB3's small init
            p.data.normal_(0.0, 0.3)
    model.save(tmp_path / "p.zip")
    pol = NumpyPolicy.load(str(tmp_path / "p.zip"))
    X = np.random.default_rng(2).normal(0.0, 2.0, (20, len(OBS_NAMES))).astype(np.float32)
    want = np.array([model.predict(x, deterministic=True)[0] for x in X])
    got = np.array([pol(x.astype(float)) for x in X])
    np.testing.assert_allclose(got, want, atol=1e-5)
    assert np.abs(got).max() > 0.1


def test_hybrid_residual_runs_and_a_zero_policy_is_hybrid(trained: Path, tmp_path: Path) -> None:
    """The mix under ``bipedrl run``: a trained policy runs; its weights zeroed (action
    exactly 0) it is ``hybrid``'s metrics.csv to the byte."""
    import zipfile

    import torch

    from bipedrl.experiment.run import run

    base = ["experiment=slope_walk", "duration=2.0", "recording.mcap=false",
            "recording.progress=off"]
    s = run(compose([*base, "controller=hybrid_residual",
                     f"controller.residual.load={trained / 'policy.zip'}"]), tmp_path / "mix",
            in_process_writer=True)
    assert s["status"] == "completed"
    zero = tmp_path / "zero.zip"
    with zipfile.ZipFile(trained / "policy.zip") as z, zipfile.ZipFile(zero, "w") as w:
        for name in z.namelist():
            data = z.read(name)
            if name == "policy.pth":
                import io

                sd = torch.load(io.BytesIO(data), weights_only=True)
                buf = io.BytesIO()
                torch.save({k: torch.zeros_like(v) for k, v in sd.items()}, buf)
                data = buf.getvalue()
            w.writestr(name, data)
    run(compose([*base, "controller=hybrid_residual", f"controller.residual.load={zero}"]),
        tmp_path / "zero", in_process_writer=True)
    run(compose([*base, "controller=hybrid"]), tmp_path / "hybrid", in_process_writer=True)
    assert (tmp_path / "zero" / "metrics.csv").read_bytes() == \
        (tmp_path / "hybrid" / "metrics.csv").read_bytes()
    assert (tmp_path / "mix" / "metrics.csv").read_bytes() != \
        (tmp_path / "hybrid" / "metrics.csv").read_bytes()


def test_carry_learner_keeps_garic_learning_across_episodes() -> None:
    """With ``carry_learner`` the second episode starts from the first one's learner (its
    weights moved); without it each reset builds a fresh learner (the same start each time)."""
    ov = ["duration=4.0", "recording.mcap=false"]  # past the stand: P2 learns in the walk
    states = {}
    for carry in (False, True):
        env = BipedWalkEnv("slope_walk", ov, carry_learner=carry)
        zero = np.zeros(len(ACTION_NAMES), np.float32)
        for ep in range(2):
            env.reset(seed=3 if ep == 0 else None)
            while not any(env.step(zero)[2:4]):
                pass
            if carry:
                states[ep] = env.learner_state
        env.close()
        assert (env.learner_state is not None) == carry
    moved = [k for k in ("anfis.consequents", "aen.A", "aen.B", "aen.C")
             if not np.array_equal(states[0][k], states[1][k])]
    assert moved  # the second episode learnt on from the first one's weights
    with pytest.raises(Exception, match="P2 learner"):
        BipedWalkEnv("slope_walk", [*ov, "controller.compensator.kind=none"], carry_learner=True)


def test_train_garic_leaves_the_same_curve_and_a_torch_policy(tmp_path: Path) -> None:
    """``algo=garic``: the controller's own learner over the env's episodes: learning.csv in
    the policy's columns, policy.pt a torch state dict, the curve drawn beside others."""
    import torch

    from bipedrl.learn.train import LEARNING_CURVE_COLUMNS, train
    from bipedrl.report.residual_curves import algo_of

    cfg = compose(["experiment=train_residual", "algo=garic", "seed=0", "duration=2.5",
                   "train.total_steps=150", "train.eval_every=70", "train.eval_episodes=1",
                   "train.checkpoint_every=0", "train.progress=false"])
    summary = train(cfg, tmp_path)
    curve = pd.read_csv(tmp_path / "learning.csv")
    assert list(curve.columns) == LEARNING_CURVE_COLUMNS
    assert curve["env_steps"].iloc[0] == 0 and curve["env_steps"].iloc[-1] >= 150
    assert np.all(np.diff(curve["env_steps"]) > 0) and (curve["zmp_err_rms"] > 0).all()
    state = torch.load(tmp_path / "policy.pt", weights_only=True)
    assert state["anfis.consequents"].shape == (2, 5, 5)
    assert summary["algo"] == "garic" and algo_of(tmp_path) == "garic"
    assert (tmp_path / "figures" / "residual_learning_curve.png").stat().st_size > 1000
