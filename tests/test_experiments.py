"""One invariant suite over every experiment in conf/experiment/ (dm_control's suite_test idea).

Each experiment file is composed as ``bipedrl run experiment=<name>`` would compose it, cut
to a short run, and checked: the state stays finite, summary.csv has every column of the
output contract with the right type, the same seed gives an identical metrics.csv, and a
fall is detected where one is forced. A new file in conf/experiment/ is covered without
editing this test. Every experiment of the biped runs on both engines (``sim=pybullet`` and,
when MuJoCo is installed, ``sim=mujoco``; issue 29).
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bipedrl.config import Config, Push, compose, conf_dir
from bipedrl.recording.columns import SUMMARY_COLUMNS

EXPERIMENTS = sorted(p.stem for p in (conf_dir() / "experiment").glob("*.yaml"))
STATUSES = {"completed", "fell", "interrupted", "diverged", "error"}
TEXT = {"experiment", "controller", "contact", "status"}
SHORT = 0.25  # s of simulated time per episode
HAS_MUJOCO = importlib.util.find_spec("mujoco") is not None


def _is_biped(name: str) -> bool:
    """The experiment runs the biped (not ``plant: toy`` / ``plant: none``), from its file."""
    text = (conf_dir() / "experiment" / f"{name}.yaml").read_text()
    return not any(line.startswith("plant:") and "biped" not in line
                   for line in text.splitlines())


CASES = [pytest.param((name, engine), id=name if engine == "pybullet" else f"{name}-{engine}",
                      marks=[] if engine == "pybullet" or HAS_MUJOCO
                      else [pytest.mark.skip(reason="mujoco is not installed")])
         for name in EXPERIMENTS for engine in ("pybullet", "mujoco")
         if engine == "pybullet" or _is_biped(name)]
"""(experiment, engine): every experiment on PyBullet, the biped's on MuJoCo too."""


def _short(name: str, engine: str = "pybullet") -> Config:
    cfg = compose([f"experiment={name}", f"sim={engine}"])
    cfg.recording.progress = "off"
    if cfg.plant != "none":
        cfg.duration = SHORT
        cfg.episodes = min(cfg.episodes, 2)
    return cfg.validate()


def _run(cfg: Config, out: Path) -> dict:
    from bipedrl.experiment.run import run

    return run(cfg, out, in_process_writer=True)


@pytest.fixture(scope="module", params=CASES)
def twice(request, tmp_path_factory) -> tuple[str, Config, Path, Path]:
    name, engine = request.param
    root = tmp_path_factory.mktemp(f"{name}_{engine}")
    for d in ("a", "b"):
        _run(_short(name, engine), root / d)
    return name, _short(name, engine), root / "a", root / "b"


def test_there_are_experiments() -> None:
    assert {"stand", "flat_halfstep", "slope_3deg", "toy_balance", "nominal"} <= set(EXPERIMENTS)


def test_summary_has_the_contract(twice) -> None:
    name, cfg, a, _ = twice
    s = pd.read_csv(a / "summary.csv", keep_default_na=False, na_values=[""])
    assert list(s.columns) == SUMMARY_COLUMNS
    assert len(s) == 1
    row = s.iloc[0]
    assert row["experiment"] == name and row["status"] in {"completed", "fell"}
    for col in SUMMARY_COLUMNS:
        v = row[col]
        if col in TEXT:
            assert isinstance(v, str) and v, col
        elif col == "fell":
            assert str(v).lower() in ("true", "false"), col
        else:  # numbers or empty (nan): never text, never ±inf
            assert isinstance(v, int | float | np.integer | np.floating), (col, v)
            assert not (isinstance(v, float) and math.isinf(v)), col
    assert row["duration_s"] > 0.0


def test_state_stays_finite(twice) -> None:
    _, cfg, a, _ = twice
    m = pd.read_csv(a / "metrics.csv")
    prefixes: tuple[str, ...] = ("q_", "qd_")  # the joints (biped; nominal: q0, q̇0)
    if cfg.plant == "biped":
        prefixes += ("base_",)
    elif cfg.plant == "toy":  # one foot, a 2-DOF ankle: the COM and the four sole sensors
        prefixes = ("com_", "F1_left", "F2_left", "F3_left", "F4_left")
    state = ["t"] + [c for c in m.columns if c.startswith(prefixes)]
    assert state
    assert np.isfinite(m[state].to_numpy()).all()


def test_same_seed_identical_metrics(twice) -> None:
    _, _, a, b = twice
    assert (a / "metrics.csv").read_bytes() == (b / "metrics.csv").read_bytes()


@pytest.mark.parametrize("case", CASES)
def test_a_forced_fall_is_detected(case: tuple[str, str], tmp_path: Path) -> None:
    cfg = _short(*case)
    if cfg.plant == "none":
        pytest.skip("no physics: the nominal gait cannot fall")
    if cfg.plant == "toy":  # the posture PD far below the pendulum's m·g·h: it tips over
        cfg.toy.kp, cfg.toy.kd_trunk, cfg.toy.start = 50.0, 0.0, "upright"
        cfg.episodes, cfg.duration = 1, 3.0
    else:  # 300 N·s at the trunk, sideways
        cfg.disturbance.pushes = [Push(link="upper_trunk", force=[0.0, 3000.0, 0.0],
                                       point=[0.0, 0.0, 0.3], start=0.0, duration=0.1)]
        cfg.episodes, cfg.duration = 1, 2.0
    s = _run(cfg.validate(), tmp_path)
    assert s["status"] == "fell" and s["fell"]
    assert 0.0 < s["fall_time_s"] < cfg.duration
    assert s["duration_s"] == pytest.approx(s["fall_time_s"] + cfg.dt, abs=2 * cfg.dt)


def test_an_impulse_lands_at_its_phase_of_a_step(tmp_path: Path) -> None:
    """disturbance.impulses: 40 N·s sideways in the middle of the half-step's step 0 is a push
    of 40/0.05 = 800 N over 50 ms starting half a period before the heel strike; it tips the
    robot over (the run without it completes: README, P3)."""
    from bipedrl.config import Impulse

    cfg = compose(["experiment=flat_halfstep", "recording.mcap=false"])
    cfg.recording.progress = "off"
    imp = Impulse(step=0, phase=0.5, impulse=[0.0, 40.0, 0.0], duration=0.05)
    push = imp.as_push([0.6], 0.75)
    assert push.force == [0.0, 800.0, 0.0]
    assert push.start == pytest.approx(0.6 - 0.375) and push.duration == 0.05
    with pytest.raises(ValueError, match="step 3"):
        Impulse(step=3).as_push([0.6], 0.75)
    cfg.disturbance.impulses = [imp]
    cfg.duration = 1.5
    s = _run(cfg.validate(), tmp_path / "pushed")
    assert s["status"] == "fell" and s["fall_time_s"] > push.start


def test_model_error_of_one_group_changes_only_that_group() -> None:
    from bipedrl.config import LINK_GROUPS
    from bipedrl.robot.params import RobotParams

    p = RobotParams()
    q = p.scaled(1.0, 1.0, {n: 1.2 for n in LINK_GROUPS["trunk"]},
                 {n: 1.0 for n in LINK_GROUPS["trunk"]})
    for name, link in p.links.items():
        k = 1.2 if name in LINK_GROUPS["trunk"] else 1.0
        assert q.links[name].mass == pytest.approx(k * link.mass)
        assert q.links[name].inertia == pytest.approx(link.inertia)
