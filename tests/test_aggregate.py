"""A sweep past a handful of runs is reported as aggregates per group, from its summaries: no
overlay of every run, the outliers named (issue 26)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from bipedrl.recording.columns import SUMMARY_COLUMNS
from bipedrl.report import aggregate, make_report


def _job(root: Path, k: int, gx: float, seed: int, status: str, err: float,
         fall: float = math.nan, cut: bool = False) -> Path:
    name = f"{k}_controller=hybrid,seed={seed},terrain.slope_x_deg={gx:g}"
    d = root / name
    (d / ".hydra").mkdir(parents=True)
    (d / ".hydra" / "overrides.yaml").write_text(
        f"- controller=hybrid\n- seed={seed}\n- terrain.slope_x_deg={gx:g}\n")
    row = dict.fromkeys(SUMMARY_COLUMNS, math.nan)
    row.update(experiment="robust_slopes", controller="hybrid", contact="footpad", seed=seed,
               status=status, slope_x_deg=gx, slope_y_deg=0.0, zmp_err_rms_x=err,
               zmp_err_rms_y=err / 2, safety_zone_fraction=0.9, fall_time_s=fall,
               duration_s=0.002 if math.isnan(fall) else fall)
    pd.DataFrame([row], columns=SUMMARY_COLUMNS).to_csv(d / "summary.csv", index=False)
    text = "t,episode,zmp_err_x\n0,0,0.01\n0.001,0,0.02\n"
    (d / "metrics.csv").write_text(text[:-3] if cut else text)
    return d


def test_a_large_sweep_gets_aggregates_and_names_its_outliers(tmp_path: Path) -> None:
    k = 0
    for gx in (-3.0, 0.0, 3.0):
        for seed in (0, 1, 2):
            _job(tmp_path, k, gx, seed, "completed", 0.020 + 0.001 * k)
            k += 1
    _job(tmp_path, k, 5.0, 0, "completed", 0.300)  # the outlier
    _job(tmp_path, k + 1, 5.0, 1, "fell", 0.050, fall=0.0015)
    _job(tmp_path, k + 2, 5.0, 2, "completed", 0.021, cut=True)
    assert k + 3 > aggregate.AGGREGATE_OVER
    make_report(tmp_path)
    figs = sorted(p.name for p in (tmp_path / "figures").iterdir())
    assert figs == ["robust_slopes_survival.png", "robust_slopes_zmp.png", "sweep_aggregate.png"]
    md = (tmp_path / "report.md").read_text()
    outliers = md.split("## Outliers", 1)[1].split("\n## ", 1)[0]
    far = outliers.split("farthest from the mean: ", 1)[1].splitlines()[0]
    assert far.startswith("`seed=0,terrain.slope_x_deg=5` 335.4 mm")  # |(0.3, 0.15)| m
    assert "fell: `seed=1,terrain.slope_x_deg=5` at 0.00 s" in outliers
    assert "ends mid-row" in md  # the cut metrics.csv, found from its last bytes alone


def test_a_small_sweep_keeps_its_overlays(tmp_path: Path) -> None:
    for k in range(aggregate.AGGREGATE_OVER + 1):
        _job(tmp_path, k, float(k), 0, "completed", 0.02)
    assert aggregate.figure(sorted(tmp_path.iterdir()), tmp_path / "f").stat().st_size > 1000
    assert aggregate.AGGREGATE_OVER == 8  # the handful the issue names ("say > 8")
