"""The compensator learns on the biped over episodes (issue 12's pieces): learning.csv and
policy.pt for every run with a learner, a frozen learner (learn=false) that neither explores
nor changes, and a resumed policy that continues the curve bit-identically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch

from bipedrl.config import Config, compose
from bipedrl.recording.columns import LEARNING_COLUMNS


def _cfg(episodes: int, **garic) -> Config:
    cfg = compose(["experiment=slope_ssp_learn", f"episodes={episodes}", "duration=0.12"])
    cfg.recording.progress = "off"
    cfg.recording.mcap = False
    for k, v in garic.items():
        setattr(cfg.controller.compensator.garic, k, v)
    return cfg.validate()


def _run(cfg: Config, out: Path) -> dict:
    from bipedrl.experiment.run import run

    return run(cfg, out, in_process_writer=True)


def test_learning_csv_and_policy_for_a_learning_run(tmp_path: Path) -> None:
    s = _run(_cfg(3), tmp_path)
    assert s["status"] == "completed" and s["episodes"] == 3
    L = pd.read_csv(tmp_path / "learning.csv")
    assert list(L.columns) == LEARNING_COLUMNS and list(L["episode"]) == [0, 1, 2]
    assert (L["sigma_mean"] > 0).all()  # it explores while it learns
    state = torch.load(tmp_path / "policy.pt", weights_only=False)
    assert {"anfis.consequents", "anfis.centres", "aen.A", "aen.B", "aen.C"} <= set(state)
    assert torch.count_nonzero(state["anfis.consequents"]) > 0  # learnt from the zero rules


def test_a_frozen_learner_does_not_explore_or_change(tmp_path: Path) -> None:
    _run(_cfg(2), tmp_path / "trained")
    policy = tmp_path / "trained" / "policy.pt"
    cfg = _cfg(2)
    cfg.controller.compensator.load = str(policy)
    cfg.controller.compensator.learn = False
    _run(cfg, tmp_path / "frozen")
    L = pd.read_csv(tmp_path / "frozen" / "learning.csv")
    assert (L["sigma_mean"] == 0.0).all()
    m = pd.read_csv(tmp_path / "frozen" / "metrics.csv")
    assert (m["sigma"] == 0.0).all()
    before = torch.load(policy, weights_only=False)
    after = torch.load(tmp_path / "frozen" / "policy.pt", weights_only=False)
    for k in ("anfis.consequents", "anfis.centres", "aen.A", "aen.B", "aen.C"):
        assert torch.equal(before[k], after[k]), k


def test_a_resumed_policy_continues_the_curve(tmp_path: Path) -> None:
    _run(_cfg(3), tmp_path / "full")
    _run(_cfg(2), tmp_path / "first")
    cfg = _cfg(1)
    cfg.controller.compensator.load = str(tmp_path / "first" / "policy.pt")
    _run(cfg, tmp_path / "rest")
    full = pd.read_csv(tmp_path / "full" / "learning.csv")
    rest = pd.read_csv(tmp_path / "rest" / "learning.csv")
    cols = ["zmp_err_rms", "r_fraction", "sigma_mean", "r_hat_mean", "v_mean"]
    np.testing.assert_array_equal(full[cols].to_numpy()[2], rest[cols].to_numpy()[0])


@pytest.mark.parametrize("kind", ["pi"])
def test_the_pi_baseline_writes_its_state_too(tmp_path: Path, kind: str) -> None:
    cfg = _cfg(1)
    cfg.controller.compensator.kind = kind
    _run(cfg, tmp_path)
    assert (tmp_path / "policy.pt").is_file() and (tmp_path / "learning.csv").is_file()


def test_a_fall_ends_its_episode_not_the_run(tmp_path: Path) -> None:
    """Learning over episodes goes on after a fall: every episode has its row (status fell),
    the TD chain is closed at each fall and the next episode restarts the motion."""
    from bipedrl.config import Push

    cfg = _cfg(3)
    cfg.duration = 0.4
    cfg.disturbance.pushes = [Push(link="upper_trunk", force=[0.0, 3000.0, 0.0],
                                   start=0.02, duration=0.1)]
    s = _run(cfg.validate(), tmp_path)
    L = pd.read_csv(tmp_path / "learning.csv")
    assert list(L["episode"]) == [0, 1, 2] and (L["status"] == "fell").all()
    assert s["status"] == "fell" and s["episodes"] == 3
    m = pd.read_csv(tmp_path / "metrics.csv")
    assert sorted(m["episode"].unique()) == [0, 1, 2]
    assert (m.groupby("episode")["t"].min() < 0.002).all()  # each restarts at t = 0


def test_learning_steps_figure(tmp_path: Path) -> None:
    """learning_steps.png is drawn from learning_steps.csv (walks) and needs nothing else."""
    from bipedrl.recording.summary import LEARNING_STEP_COLUMNS
    from bipedrl.report.learning import learning_figures

    pd.DataFrame([{c: 0.0 for c in LEARNING_COLUMNS} | {"episode": e, "status": "fell"}
                  for e in range(2)]).to_csv(tmp_path / "learning.csv", index=False)
    rows = [{"episode": e, "step": k, "foot": "right", "t_touchdown_s": 0.75 * k,
             "zmp_err_rms_ssp": 0.01 * k, "zmp_err_rms_dsp": 0.02, "r_hat_abs_mean": 0.1,
             "sigma_mean": 1.0, "fell": k == 3} for e in range(2) for k in range(1, 4)]
    pd.DataFrame(rows, columns=LEARNING_STEP_COLUMNS).to_csv(tmp_path / "learning_steps.csv",
                                                             index=False)
    out = learning_figures(tmp_path)
    assert tmp_path / "figures" / "learning_steps.png" in out
    assert (tmp_path / "figures" / "learning_steps.png").stat().st_size > 10_000
