"""Issue 15: one definition of the impact measures (bipedrl/recording/steps.py) — on landings
made by hand, and against a landing computed by hand from a recorded run's metrics.csv, for
steps.csv, summary.csv and the figures alike."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from written import at_digits

from bipedrl.recording.steps import (
    AIRBORNE_S,
    IMPACT_WINDOW_S,
    LOAD_N,
    STEP_COLUMNS,
    TOUCH_N,
    impact_summary,
    step_table,
    steps_from_frame,
    touchdowns,
)

DT = 1e-3


def _landing(n: int = 1000, td: int = 500, profile=None, gap: tuple[int, int] | None = None):
    """Left foot loaded throughout; the right foot lands at row ``td`` with ``profile`` (N per
    row from the touch-down on), optionally off again over rows ``gap`` = [a, b)."""
    t = np.arange(n) * DT
    fz = np.zeros((n, 2))
    fz[:, 0] = 700.0
    prof = np.asarray(profile if profile is not None else [300.0], float)
    fz[td:, 1] = np.resize(prof, n - td) if len(prof) < n - td else prof[:n - td]
    if gap is not None:
        fz[gap[0]:gap[1], 1] = 0.0
    return t, fz


def _table(t, fz, nominal=(0.52,)):
    n = len(t)
    sole_x = np.stack([np.zeros(n), np.full(n, 0.4)], axis=1)
    err = np.zeros((n, 2))
    err[:, 0] = 0.1  # 0.1 m everywhere
    in_z1 = np.ones(n, bool)
    double = (fz > TOUCH_N).all(axis=1)
    return step_table(t, fz, sole_x, err, in_z1, ~double, double, np.asarray(nominal))


def test_hand_made_landing() -> None:
    # strike: rises to 300 N at +10 ms, then 100 N; a 900 N load at +60 ms (after the window)
    prof = np.full(500, 100.0)
    prof[:10] = np.linspace(30.0, 300.0, 10)
    prof[60:70] = 900.0
    t, fz = _landing(profile=prof)
    (row,) = _table(t, fz)
    assert set(row) == set(STEP_COLUMNS)
    assert row["foot"] == "right" and row["t_touchdown_s"] == pytest.approx(0.5)
    assert row["peak_fz"] == 300.0 and row["t_peak_after_s"] == pytest.approx(0.009)
    assert row["fz_max_step"] == 900.0  # beyond the window: not the strike, but reported
    assert row["t_touchdown_nominal_s"] == 0.52
    assert row["step_length_m"] == pytest.approx(0.4)
    assert row["zmp_err_rms_dsp"] == pytest.approx(0.1) and math.isnan(row["zmp_err_rms_ssp"])
    assert row["z1_back_s"] == 0.0  # inside Z1 from the touch-down on
    assert impact_summary([row]) == (300.0, 0.0)


def test_dsp_error_against_p_d() -> None:
    # |ZMP − p_d| = 0.03 m in x, 0.04 in y (0.05 m) in double support, 1 m in single support:
    # the step's zmp_err_rms_dsp_pd is 0.05; without p_d it is empty
    t, fz = _landing(profile=np.full(500, 300.0), gap=(700, 800))
    n = len(t)
    sole_x = np.stack([np.zeros(n), np.full(n, 0.4)], axis=1)
    double = (fz > TOUCH_N).all(axis=1)
    err_pd = np.where(double[:, None], [0.03, 0.04], [1.0, 0.0])
    rows = step_table(t, fz, sole_x, np.zeros((n, 2)), np.ones(n, bool), ~double, double,
                      np.asarray([0.5]), err_pd)
    assert rows[0]["zmp_err_rms_dsp_pd"] == pytest.approx(0.05)
    assert rows[0]["zmp_err_rms_dsp"] == 0.0
    assert math.isnan(_table(t, fz)[0]["zmp_err_rms_dsp_pd"])


def test_a_run_that_ends_inside_the_window_has_no_peak() -> None:
    w = int(round(IMPACT_WINDOW_S / DT))
    t, fz = _landing(n=500 + w - 1, profile=np.linspace(20.0, 2000.0, 200))
    (row,) = _table(t, fz)
    assert math.isnan(row["peak_fz"])  # still rising when the record ends: not a peak
    assert math.isnan(impact_summary([row])[0])
    t, fz = _landing(n=500 + w, profile=np.linspace(20.0, 2000.0, 200))
    assert _table(t, fz)[0]["peak_fz"] == pytest.approx(fz[500 + w - 1, 1])


def test_a_dropout_is_not_a_landing_but_a_flight_is() -> None:
    need = int(round(AIRBORNE_S / DT))
    t, fz = _landing(gap=(600, 600 + need - 1))  # off for less than AIRBORNE_S
    assert [e.row for e in touchdowns(t, fz)] == [500]
    t, fz = _landing(gap=(600, 600 + need))  # a flight of AIRBORNE_S: it lands again
    assert [e.row for e in touchdowns(t, fz)] == [500, 600 + need]
    t, fz = _landing(td=0)  # on the ground from the first row: it did not land
    assert touchdowns(t, fz) == []


def test_noisy_sensors_under_a_foot_in_the_air_are_not_landings() -> None:
    # the readings of σ = 5 N on each of 4 sensors, clipped at 0 (contact.sensor_noise): the
    # sum crosses TOUCH_N every few rows in the air; the foot strikes at row 500
    rng = np.random.default_rng(0)
    t, fz = _landing(profile=np.linspace(20.0, 400.0, 20).tolist() + [400.0] * 480)
    air = np.maximum(0.0, rng.normal(0.0, 5.0, (500, 4))).sum(axis=1)
    assert (air > TOUCH_N).sum() > 50 and air.max() < LOAD_N  # the premise
    fz[:500, 1] = air
    fz[488:500, 1] = 3.0
    fz[490, 1] = 2.0 * TOUCH_N  # noise above TOUCH_N 10 ms before the strike is not the strike
    fz[1:, 0] += np.maximum(0.0, rng.normal(0.0, 5.0, 999))
    assert [(e.row, e.foot) for e in touchdowns(t, fz)] == [(500, 1)]


def test_a_contact_that_never_carries_load_n_is_not_a_landing() -> None:
    t, fz = _landing(profile=[0.8 * LOAD_N])
    assert touchdowns(t, fz) == []
    t, fz = _landing(profile=[0.8 * LOAD_N] * 30 + [LOAD_N])  # it does, later in the contact
    assert [e.row for e in touchdowns(t, fz)] == [500]


def test_z1_back_is_the_first_hold_inside() -> None:
    t, fz = _landing()
    n = len(t)
    in_z1 = np.ones(n, bool)
    in_z1[500:560] = False
    in_z1[545:550] = True  # 5 ms inside, less than Z1_HOLD_S: not back yet
    sole_x = np.zeros((n, 2))
    (row,) = step_table(t, fz, sole_x, np.zeros((n, 2)), in_z1, np.zeros(n, bool),
                        np.ones(n, bool), np.array([]))
    assert row["z1_back_s"] == pytest.approx(0.060)
    assert math.isnan(row["t_touchdown_nominal_s"])


# ------------------------------------------------------------------ a recorded landing
@pytest.fixture(scope="module")
def landing_run(tmp_path_factory) -> Path:
    """flat_halfstep, tracking only, to 0.7 s: the right foot lands at ≈ 0.57 s."""
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    out = tmp_path_factory.mktemp("landing")
    cfg = compose(["experiment=flat_halfstep", "controller=tracking", "duration=0.7"])
    cfg.recording.progress = "off"
    run(cfg.validate(), out, in_process_writer=True)
    return out


def test_impact_definition_against_a_hand_computed_landing(landing_run: Path) -> None:
    m = pd.read_csv(landing_run / "metrics.csv")
    fz = m["fz_right"].to_numpy()
    # by hand: the first row above 10 N after ≥ 5 rows at or below it; max over the next 30
    i = next(k for k in range(5, len(fz)) if fz[k] > 10.0 and (fz[k - 5:k] <= 10.0).all())
    peak = fz[i:i + 30].max()
    ph = m["phase"].to_numpy()
    nominal = m["t"].to_numpy()[1:][(ph[:-1] == "ssp") & (ph[1:] == "dsp")][0]
    steps = pd.read_csv(landing_run / "steps.csv")
    s = pd.read_csv(landing_run / "summary.csv").iloc[0]
    assert list(steps.columns) == STEP_COLUMNS
    assert steps.loc[0, "foot"] == "right"
    assert steps.loc[0, "t_touchdown_s"] == pytest.approx(m["t"].iloc[i])
    assert steps.loc[0, "t_touchdown_nominal_s"] == pytest.approx(nominal)
    assert steps.loc[0, "peak_fz"] == pytest.approx(peak, rel=1e-6)
    assert s["impact_peak_fz"] == pytest.approx(steps["peak_fz"].max(), rel=1e-9)
    # the figures use the same rows: Fig. 13's bold curve and marker are this step
    from bipedrl.report.impact import RunCurves, _events

    (event, bold), = _events(RunCurves("x", "tracking", m), single=False)
    assert bold and event["peak_fz"] == at_digits(s["impact_peak_fz"])  # metrics.csv: %.9g
    # cut the record inside the window: the value is empty, not the force reached so far
    cut = m[m["t"] < m["t"].iloc[i] + 0.01]
    assert math.isnan(impact_summary(steps_from_frame(cut))[0])


def test_recorded_learning_columns_are_empty_without_a_learner(landing_run: Path) -> None:
    text = (landing_run / "metrics.csv").read_text().splitlines()
    head = text[0].split(",")
    cols = [head.index(c) for c in ("R_hat", "v", "sigma")]
    assert all(line.split(",")[c] == "" for line in text[1:] for c in cols)
    assert "nan" not in (landing_run / "metrics.csv").read_text()
    m = pd.read_csv(landing_run / "metrics.csv")
    assert m["R"].notna().all()  # the penalty is a measurement and applies to every run
    for c in ("Fx_left", "Fy_left", "Fz_left", "Fx_right", "Fy_right", "Fz_right"):
        assert m[c].notna().all()
    # on flat ground the world F_z of a foot is its sole-normal force
    np.testing.assert_allclose(m["Fz_left"], m["fz_left"], rtol=1e-6, atol=1e-3)


def test_both_feet_landing_at_the_same_step() -> None:
    """After a flight both feet can touch down at the same control step: each landing is a
    step, and the first one's span is that one row (it was empty, and the writer failed with
    'zero-size array to reduction operation fmax')."""
    import numpy as np

    from bipedrl.recording.steps import step_table

    n = 60
    t = np.arange(n) * 1e-3
    fz = np.zeros((n, 2))
    fz[:10] = 400.0  # standing
    fz[30:] = 500.0  # both feet land at row 30
    sole_x = np.tile([0.0, 0.4], (n, 1))
    rows = step_table(t, fz, sole_x, np.zeros((n, 2)), np.ones(n, bool),
                      np.zeros(n, bool), fz.min(axis=1) > 10, np.array([]))
    assert [r["t_touchdown_s"] for r in rows] == [0.03, 0.03]
    assert rows[0]["fz_max_step"] == 500.0 and rows[1]["fz_max_step"] == 500.0


def test_p_d_is_recorded_past_the_first_batch_without_a_learner(tmp_path: Path) -> None:
    """q_ref without a learner (the writer holds one batch of rows, not the episode): zmpd_x,
    zmpd_y fill every row of metrics.csv past the first batch, and match q_ref's p_d, which
    stays near the nominal ZMP (within the foot's size)."""
    from bipedrl.config import compose
    from bipedrl.experiment.loop import FLUSH
    from bipedrl.experiment.run import run

    cfg = compose(["experiment=flat_halfstep", "controller=tracking", "controller.qref=true",
                   "duration=0.6"])
    cfg.recording.progress = "off"
    run(cfg.validate(), tmp_path, in_process_writer=True)
    m = pd.read_csv(tmp_path / "metrics.csv")
    assert len(m) > 2 * FLUSH
    assert m["zmpd_x"].notna().all() and m["zmpd_y"].notna().all()
    # p_d − ZMP₀ = (ZMP − ZMP₀) − (ZMP − p_d): within the sole's half length of the nominal
    off = np.hypot(m["zmpd_x"] - (m["zmp_x"] - m["zmp_err_x"]),
                   m["zmpd_y"] - (m["zmp_y"] - m["zmp_err_y"]))
    assert off.max() < 0.15
