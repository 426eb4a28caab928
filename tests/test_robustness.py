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


def _model_job(root: Path, name: str, ctrl: str, group: str | None, factor: float, noise: float,
               seed: int, status: str | None, fall: float = math.nan, ex: float = 0.05,
               ey: float = 0.02, extra: tuple[str, ...] = ()) -> None:
    """A robust_model job: its saved config (the cell), its command-line overrides (the cell's,
    the seed's and ``extra``) and, unless ``status`` is None (a job that never wrote one), its
    summary."""
    from omegaconf import OmegaConf

    d = root / name
    (d / ".hydra").mkdir(parents=True)
    cell = f"robot.model_error={{{group}:{{mass:{factor}}}}}" if group else "robot.model_error={}"
    OmegaConf.save(OmegaConf.create([cell, f"contact.sensor_noise={noise:g}",
                                     "experiment=robust_model", f"controller={ctrl}",
                                     *extra, f"seed={seed}"]), d / ".hydra" / "overrides.yaml")
    err = {g: {"mass": factor if g == group else 1.0, "inertia": 1.0}
           for g in ("trunk", "legs", "arms")}
    OmegaConf.save({"seed": seed, "controller": {"name": ctrl},
                    "contact": {"sensor_noise": noise},
                    "robot": {"model_mass_scale": 1.0, "model_inertia_scale": 1.0,
                              "model_error": err}}, d / ".hydra" / "config.yaml")
    if status is None:
        return
    row = dict.fromkeys(SUMMARY_COLUMNS, math.nan)
    row.update(experiment="robust_model", controller=ctrl, contact="footpad", seed=seed,
               status=status, fell=status == "fell", fall_time_s=fall, zmp_err_rms_x=ex,
               zmp_err_rms_y=ey)
    pd.DataFrame([row], columns=SUMMARY_COLUMNS).to_csv(d / "summary.csv", index=False)


def test_model_error_table_per_cell_over_seeds(tmp_path: Path) -> None:
    """Per controller and cell: survival (yes / no for one seed, k / n over seeds), the fall
    time of those that fell and the ZMP error RMS as mean ± Student's 95 % interval; a job
    that errored or never wrote its summary is named and enters no number."""
    # tracking, three seeds per cell: exact stands; trunk ×0.8 falls twice; noise 5 N once
    for s in range(3):
        _model_job(tmp_path, f"{s}_exact", "tracking", None, 1.0, 0.0, s, "completed",
                   ex=0.01 * (1 + s), ey=0.002)
        _model_job(tmp_path, f"{3 + s}_trunk", "tracking", "trunk", 0.8, 0.0, s,
                   "fell" if s < 2 else "completed", fall=4.0 + s, ex=0.1)
        _model_job(tmp_path, f"{6 + s}_noise", "tracking", None, 1.0, 5.0, s,
                   "fell" if s == 0 else "completed", fall=5.5)
    # hybrid, one seed: legs ×1.2 fell, arms ×1.2 errored, legs ×0.8 never finished
    _model_job(tmp_path, "10_exact", "hybrid", None, 1.0, 0.0, 0, "completed", ex=0.03)
    _model_job(tmp_path, "11_legs", "hybrid", "legs", 1.2, 0.0, 0, "fell", fall=4.686)
    _model_job(tmp_path, "12_arms", "hybrid", "arms", 1.2, 0.0, 0, "error", ex=1e6)
    _model_job(tmp_path, "13_legs_light", "hybrid", "legs", 0.8, 0.0, 0, None)
    df = robustness.model_table(sorted(tmp_path.iterdir()))
    assert len(df) == 13 and robustness.is_model_sweep(df)
    assert not robustness.is_slope_sweep(robustness.slope_table(sorted(tmp_path.iterdir())))
    md = robustness.model_markdown(df)
    rows = [line for line in md.splitlines() if line.startswith("| ") and "---" not in line]
    ci = 4.303 * 0.01 / math.sqrt(3)  # Student t(2) · std(10, 20, 30 mm) / √3, in m
    assert rows[1:] == [
        "| hybrid | exact | 0 N | yes | — | 30.0 mm | 20.0 mm |",
        "| hybrid | legs mass ×1.2 | 0 N | no | 4.69 s | 50.0 mm | 20.0 mm |",
        f"| tracking | exact | 0 N | 3 / 3 | — | 20.0 ± {1e3 * ci:.1f} mm | 2.0 ± 0.0 mm |",
        "| tracking | exact | 5 N | 2 / 3 | 5.50 s (1 fell) | 50.0 ± 0.0 mm | 20.0 ± 0.0 mm |",
        # falls at 4 and 5 s: t(1) · std / √2 = 12.71 · 0.7071 / 1.4142 = 6.36 s
        "| tracking | trunk mass ×0.8 | 0 N | 1 / 3 | 4.50 ± 6.36 s (2 fell) | 100.0 ± 0.0 mm "
        "| 20.0 ± 0.0 mm |",
    ]
    assert "`12_arms` (error)" in md and "`13_legs_light` (missing)" in md
    assert "1000000" not in md and "1e+09" not in md  # the errored job's numbers: nowhere


def test_sweep_tables_keep_other_overrides_apart(tmp_path: Path) -> None:
    """Jobs that differ in an override other than the seed and the cell (here
    ``controller.observer_tau``) are two rows of the model table and two groups of the
    comparison table, never pooled as seeds."""
    from bipedrl.report.tables import comparison_table, variant

    for s in range(2):
        _model_job(tmp_path, f"{s}_off", "hybrid", "trunk", 1.2, 0.0, s, "fell", fall=5.8,
                   extra=("controller.observer_tau=0",))
        _model_job(tmp_path, f"{2 + s}_on", "hybrid", "trunk", 1.2, 0.0, s, "completed",
                   ex=0.05, extra=("controller.observer_tau=0.05", f"recording.mcap={s == 0}"))
    assert variant(tmp_path / "0_off", ("robot.model_error", "contact.sensor_noise")) == \
        "controller.observer_tau=0"
    # how a run is recorded is no variant: the two seeds of "on" differ in it and still pool
    assert variant(tmp_path / "2_on", ("robot.model_error", "contact.sensor_noise")) == \
        "controller.observer_tau=0.05"
    md = robustness.model_markdown(robustness.model_table(sorted(tmp_path.iterdir())))
    assert "| hybrid (controller.observer_tau=0) | trunk mass ×1.2 | 0 N | 0 / 2 |" in md
    assert "| hybrid (controller.observer_tau=0.05) | trunk mass ×1.2 | 0 N | 2 / 2 |" in md
    table = comparison_table(sorted(tmp_path.iterdir()))
    rows = [r for r in table.splitlines()[2:]]
    assert len(rows) == 2 and sum("observer_tau=0.05" in r for r in rows) == 1, table
