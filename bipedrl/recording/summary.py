"""``summary.csv``: one row per run, from the metric rows of its last episode (pure)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from bipedrl.recording.columns import COL, N_METRICS, SUMMARY_COLUMNS
from bipedrl.recording.steps import impact_summary, is_gait, steps_from_rows

META_KEYS = ("experiment", "controller", "contact", "seed", "status", "robot_mass_kg",
             "slope_x_deg", "slope_y_deg", "episodes", "fall_time_s", "wall_time_s",
             "pad_deflection_mm", "step_length_m", "step_period_s", "loop_us_per_step")
"""What the caller knows and the rows do not (copied into the summary as given)."""


def summarize(rows: np.ndarray, meta: dict[str, Any], dt: float) -> dict[str, Any]:
    """The summary row. ``rows`` (n, N_METRICS) with the balance columns filled; ``meta`` holds
    :data:`META_KEYS`. A value that does not apply is nan (an empty CSV cell), never invented."""
    nan = math.nan
    out: dict[str, Any] = {c: nan for c in SUMMARY_COLUMNS}
    out.update({k: meta.get(k, nan) for k in META_KEYS})
    out["fell"] = meta.get("status") == "fell"
    if not out["fell"]:
        out["fall_time_s"] = nan
    if len(rows) == 0:
        out["duration_s"] = 0.0
        return out
    C = COL
    t = rows[:, C["t"]]
    out["duration_s"] = float(t[-1] + dt)
    ex, ey = rows[:, C["zmp_err_x"]], rows[:, C["zmp_err_y"]]
    ok = np.isfinite(ex) & np.isfinite(ey)
    if ok.any():
        out["zmp_err_rms_x"] = float(np.sqrt(np.mean(ex[ok] ** 2)))
        out["zmp_err_rms_y"] = float(np.sqrt(np.mean(ey[ok] ** 2)))
        out["zmp_err_max"] = float(np.max(np.hypot(ex[ok], ey[ok])))
    out["safety_zone_fraction"] = float(np.mean(rows[:, C["in_safety_zone"]] > 0.5))
    margins = rows[:, C["zmp_margin"]]
    if np.isfinite(margins).any():
        out["min_zmp_margin"] = float(np.nanmin(margins))
    last = rows[-1]
    b = C["dq_1"]
    out["dq_rms_final"] = float(np.sqrt(np.mean(last[b: b + 54: 3] ** 2)))
    out["dqd_rms_final"] = float(np.sqrt(np.mean(last[b + 1: b + 54: 3] ** 2)))
    out["saturated_fraction"] = float(np.mean(rows[:, C["n_saturated"]] > 0))
    last_s = t >= t[-1] - 1.0 + 1e-9
    out["fz_mean_last_s"] = float(np.mean(rows[last_s, C["fz_left"]]
                                          + rows[last_s, C["fz_right"]]))
    if is_gait(rows[:, C["phase"]]):  # one definition with steps.csv and the figures
        peak, back = impact_summary(steps_from_rows(rows))
        out["impact_peak_fz"], out["impact_zmp_recovery_s"] = peak, back
    wall = meta.get("wall_time_s", nan)
    out["real_time_factor"] = out["duration_s"] / wall if wall and wall > 0 else nan
    return out


def learning_row(ep: int, status: str, rows: np.ndarray,
                 p_dr: np.ndarray | None = None) -> dict[str, Any]:
    """One row of ``learning.csv`` (:data:`~bipedrl.recording.columns.LEARNING_COLUMNS`) from
    an episode's metric rows (balance columns filled); ``p_dr`` (n, 2) N·m where known."""
    ex, ey = rows[:, COL["zmp_err_x"]], rows[:, COL["zmp_err_y"]]
    ok = np.isfinite(ex) & np.isfinite(ey)
    rx = float(np.sqrt(np.mean(ex[ok] ** 2))) if ok.any() else math.nan
    ry = float(np.sqrt(np.mean(ey[ok] ** 2))) if ok.any() else math.nan
    rh, v, sg = rows[:, COL["R_hat"]], rows[:, COL["v"]], rows[:, COL["sigma"]]
    n = len(rows)
    p_dr = np.full((n, 2), math.nan) if p_dr is None else p_dr

    def mean(x: np.ndarray) -> float:  # over the steps where it applies (P2 ran)
        ok = np.isfinite(x)
        return float(np.mean(x[ok])) if ok.any() else math.nan

    return {
        "episode": ep, "status": status, "zmp_err_rms": math.hypot(rx, ry),
        "zmp_err_rms_x": rx, "zmp_err_rms_y": ry,
        "r_fraction": float(np.nanmean(rows[:, COL["R"]])) if n else math.nan,  # binary R
        "sigma_mean": mean(sg), "r_hat_mean": mean(rh), "r_hat_abs_mean": mean(np.abs(rh)),
        "v_mean": mean(v),
        "p_dr_x_mean": mean(p_dr[:, 0]), "p_dr_y_mean": mean(p_dr[:, 1]),
    }


LEARNING_STEP_COLUMNS = ["episode", "step", "foot", "t_touchdown_s", "zmp_err_rms_ssp",
                         "zmp_err_rms_dsp", "r_hat_abs_mean", "sigma_mean", "fell"]
"""learning_steps.csv: one row per step of a walk with a learner (from the step's touch-down
to the next one); ZMP errors m, σ N·m, R̂ dimensionless, ``fell`` the episode fell in it."""


def learning_steps(ep: int, status: str, rows: np.ndarray) -> list[dict[str, Any]]:
    """The rows of ``learning_steps.csv`` for one episode's metric rows (balance filled)."""
    from bipedrl.recording.steps import steps_from_rows

    steps = steps_from_rows(rows)
    t = rows[:, COL["t"]]
    out = []
    for k, st in enumerate(steps):
        t1 = steps[k + 1]["t_touchdown_s"] if k + 1 < len(steps) else math.inf
        span = (t >= st["t_touchdown_s"]) & (t < t1)
        rh, sg = rows[span, COL["R_hat"]], rows[span, COL["sigma"]]
        out.append({"episode": ep, "step": st["step"], "foot": st["foot"],
                    "t_touchdown_s": st["t_touchdown_s"],
                    "zmp_err_rms_ssp": st["zmp_err_rms_ssp"],
                    "zmp_err_rms_dsp": st["zmp_err_rms_dsp"],
                    "r_hat_abs_mean": float(np.nanmean(np.abs(rh))) if np.isfinite(rh).any()
                    else math.nan,
                    "sigma_mean": float(np.nanmean(sg)) if np.isfinite(sg).any() else math.nan,
                    "fell": status == "fell" and k + 1 == len(steps)})
    return out


def config_meta(cfg: Any, status: str, wall: float) -> dict[str, Any]:
    """The :data:`META_KEYS` a run's config fixes (experiment, controller, contact, seed,
    slopes, episodes), with ``status`` and the wall time, s. ``cfg``: the typed Config."""
    return {"experiment": cfg.name, "controller": cfg.controller.name,
            "contact": cfg.contact.kind, "seed": cfg.seed, "status": status,
            "slope_x_deg": cfg.terrain.slope_x_deg, "slope_y_deg": cfg.terrain.slope_y_deg,
            "episodes": cfg.episodes, "wall_time_s": wall}


def write_setup_summary(cfg: Any, out: Path, status: str, wall: float) -> None:
    """summary.csv of a run stopped before its first step (no metrics, no log): what the config
    says, ``status`` and zero duration. ``cfg``: the typed :class:`~bipedrl.config.Config`."""
    import pandas as pd

    row = summarize(np.empty((0, N_METRICS)), config_meta(cfg, status, wall), cfg.dt)
    pd.DataFrame([row], columns=SUMMARY_COLUMNS).to_csv(Path(out) / "summary.csv", index=False)


def status_line(summary: dict[str, Any], folder: str | Path) -> str:
    """The console's last line of a run: status, fall time, ZMP error RMS x / y, the fraction
    of steps inside Z1 and the run folder (``summary``: the summary.csv row)."""
    def num(key: str, scale: float = 1.0, fmt: str = "{:.1f}") -> str:
        v = summary.get(key, math.nan)
        try:
            v = float(v)
        except (TypeError, ValueError):
            return "-"
        return fmt.format(scale * v) if math.isfinite(v) else "-"

    fall = f"fell at {num('fall_time_s', fmt='{:.3f}')} s" if str(summary.get("fell")) in (
        "True", "true", "1") else "no fall"
    return (f"status {summary.get('status')} | {fall} | ZMP error RMS x / y "
            f"{num('zmp_err_rms_x', 1e3)} / {num('zmp_err_rms_y', 1e3)} mm | in Z1 "
            f"{num('safety_zone_fraction', 100.0)} % | run folder {folder}")
