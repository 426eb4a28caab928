"""Sweeps scale out through Hydra's launchers: the same `bipedrl run -m` on submitit's local
executor (the SLURM launcher's twin on one machine) gives one complete run folder per job."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("hydra_plugins.hydra_submitit_launcher")


def test_submitit_local_runs_a_sweep(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep"
    r = subprocess.run(
        [sys.executable, "-m", "bipedrl", "run", "-m", "experiment=stand", "duration=0.2",
         "seed=0,1", "recording.mcap=false", "hydra/launcher=submitit_local",
         f"hydra.sweep.dir={sweep}"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, env=dict(os.environ))
    assert r.returncode == 0, r.stderr[-2000:]
    jobs = sorted(p.parent.name.lower() for p in sweep.glob("*/summary.csv"))
    assert jobs == ["0_duration=0.2,recording.mcap=false,seed=0",
                    "1_duration=0.2,recording.mcap=false,seed=1"]
    for p in sweep.glob("*/summary.csv"):
        row = pd.read_csv(p).iloc[0]
        assert row["status"] == "completed" and row["duration_s"] > 0.19


def test_launcher_settings_pass_the_folder_check(tmp_path: Path) -> None:
    """`hydra/launcher=joblib hydra.launcher.n_jobs=2`: the launcher's own keys are known when
    the output folder is resolved before Hydra runs (they were refused, exit 2)."""
    sweep = tmp_path / "sweep"
    r = subprocess.run(
        [sys.executable, "-m", "bipedrl", "run", "-m", "experiment=stand", "duration=0.1",
         "seed=0,1", "recording.mcap=false", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
         f"hydra.sweep.dir={sweep}"],
        cwd=tmp_path, capture_output=True, text=True, timeout=600, env=dict(os.environ))
    assert r.returncode == 0, r.stderr[-2000:]
    assert len(list(sweep.glob("*/summary.csv"))) == 2
