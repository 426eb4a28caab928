"""The robustness maps of a slope sweep (issue 13): falls are counted as outcomes, jobs that
failed or left no summary are named and enter no number, and the 95 % interval is Student's."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from bipedrl.recording.columns import SUMMARY_COLUMNS
from bipedrl.report import robustness


def _job(root: Path, name: str, ctrl: str, gx: float, gy: float, seed: int, status: str,
         err: float = 0.01) -> None:
    d = root / name
    (d / ".hydra").mkdir(parents=True)
    row = dict.fromkeys(SUMMARY_COLUMNS, math.nan)
    row.update(experiment="robust_slopes", controller=ctrl, contact="footpad", seed=seed,
               status=status, slope_x_deg=gx, slope_y_deg=gy, zmp_err_rms_x=err,
               zmp_err_rms_y=0.0)
    pd.DataFrame([row], columns=SUMMARY_COLUMNS).to_csv(d / "summary.csv", index=False)


def test_slope_sweep_maps_and_table(tmp_path: Path) -> None:
    k = 0
    for ctrl in ("tracking", "hybrid"):
        for gx in (0.0, 3.0):
            for gy in (0.0, 2.0):
                for seed in (0, 1):
                    fell = ctrl == "tracking" and gx == 3.0 and seed == 1
                    _job(tmp_path, f"{k}_job", ctrl, gx, gy, seed,
                         "fell" if fell else "completed", err=0.01 * (1 + seed))
                    k += 1
    _job(tmp_path, "99_broken", "hybrid", 3.0, 2.0, 2, "error")
    (tmp_path / "98_nosummary" / ".hydra").mkdir(parents=True)
    jobs = sorted(p for p in tmp_path.iterdir() if p.is_dir())
    df = robustness.slope_table(jobs)
    assert len(df) == k + 1 and robustness.is_slope_sweep(df)  # the job without summary: none
    md = robustness.markdown(df)
    assert "| tracking | 2 / 4 | 6 / 8 |" in md  # γ1 = 3° cells lost a seed each
    assert "| hybrid | 4 / 4 | 8 / 8 |" in md  # the errored job enters no count
    assert "`99_broken` (error)" in md
    paths = robustness.maps(df, tmp_path / "figures")
    assert [p.name for p in paths] == ["robust_slopes_survival.png", "robust_slopes_zmp.png"]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_ci95_is_students() -> None:
    m, h = robustness.ci95([1.0, 2.0, 3.0])
    assert m == 2.0 and h == pytest.approx(4.303 * 1.0 / math.sqrt(3), rel=1e-3)
    assert math.isnan(robustness.ci95([1.0])[1]) and math.isnan(robustness.ci95([])[0])


def test_push_table_largest_impulse_survived(tmp_path: Path) -> None:
    from omegaconf import OmegaConf

    grid = {("tracking", "sagittal"): [False, False, True],  # fell at 20 N·s
            ("tracking", "lateral"): [False, False, False],
            ("hybrid", "sagittal"): [True, True, True],
            ("hybrid", "lateral"): [False, True, True]}
    k = 0
    for (ctrl, d), falls in grid.items():
        for imp, fell in zip((5.0, 10.0, 20.0), falls, strict=True):
            _job(tmp_path, f"{k}_p", ctrl, 0.0, 0.0, 0, "fell" if fell else "completed")
            OmegaConf.save({"disturbance": {"test_push": {"impulse": imp, "direction": d,
                                                          "phase": 0.5}}},
                           tmp_path / f"{k}_p" / ".hydra" / "config.yaml")
            k += 1
    df = robustness.push_table(sorted(tmp_path.iterdir()))
    assert robustness.is_push_sweep(df)
    md = robustness.push_markdown(df)
    assert "| tracking | sagittal | 10 N·s |" in md
    assert "| tracking | lateral | ≥ 20 N·s |" in md
    assert "| hybrid | sagittal | < 5 N·s |" in md
    assert "| hybrid | lateral | 5 N·s |" in md
