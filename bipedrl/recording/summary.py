"""``summary.csv``: one row per run, from the metric rows of its last episode (pure)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from bipedrl.recording.columns import COL, N_METRICS, SUMMARY_COLUMNS
from bipedrl.recording.steps import impact_summary, is_gait

META_KEYS = ("experiment", "controller", "contact", "seed", "status", "robot_mass_kg",
             "slope_x_deg", "slope_y_deg", "episodes", "fall_time_s", "wall_time_s",
             "pad_deflection_mm", "step_length_m", "step_period_s", "loop_us_per_step")
"""What the caller knows and the rows do not (copied into the summary as given)."""


def summarize(rows: np.ndarray, meta: dict[str, Any], dt: float) -> dict[str, Any]:
    """The summary row. ``rows`` (n, N_METRICS) with the balance columns filled; ``meta`` holds
    :data:`META_KEYS`. A value that does not apply is nan (an empty CSV cell), never invented.
    (:class:`SummaryAccumulator` of one batch: the writer hands it the rows batch by batch.)"""
    acc = SummaryAccumulator()
    acc.add(rows)
    return acc.result(meta, dt)


STEP_INPUTS = ("t", "fz_left", "fz_right",
               *(f"corner_x_{s}_{k}" for s in ("left", "right") for k in range(1, 5)),
               "zmp_err_x", "zmp_err_y", "in_safety_zone", "phase", "support",
               "zmp_x", "zmp_y", "zmpd_x", "zmpd_y")
"""The metric columns :func:`~bipedrl.recording.steps.steps_from_columns` reads."""


class SummaryAccumulator:
    """:func:`summarize` of rows handed over batch by batch (issue 30: the writer kept every
    row of the episode, ≈ 1.3 kB a step, to summarise it at the end).

    Kept per row: the squared ZMP errors x and y of the rows that have one (16 bytes; their
    mean is numpy's pairwise sum over the whole array, which only the whole array gives bit for
    bit) and, with ``keep_steps`` (a gait), the :data:`STEP_INPUTS` columns of steps.csv
    (120 bytes). Everything else is a count, an extremum, the last row or the last second
    (fz_mean_last_s). The result is the same row, bit for bit, as :func:`summarize` of all
    the rows."""

    def __init__(self, keep_steps: bool = True):
        self.keep_steps = keep_steps
        self.n = 0
        self.ex2: list[np.ndarray] = []
        self.ey2: list[np.ndarray] = []
        self.err_max: list[float] = []  # per batch
        self.margin_min: list[float] = []  # per batch, where one is finite
        self.in_z1 = 0
        self.saturated = 0
        self.last: np.ndarray | None = None
        self.tail: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (t, fz_l, fz_r)
        self.gait = False
        self.cols: dict[str, list[np.ndarray]] = {c: [] for c in STEP_INPUTS}
        self._steps: list[dict] | None = None

    def add(self, rows: np.ndarray) -> None:
        """Take the rows (m, N_METRICS), balance columns filled, in time order."""
        if len(rows) == 0:
            return
        C = COL
        ex, ey = rows[:, C["zmp_err_x"]], rows[:, C["zmp_err_y"]]
        ok = np.isfinite(ex) & np.isfinite(ey)
        if ok.any():
            self.ex2.append(ex[ok] ** 2)
            self.ey2.append(ey[ok] ** 2)
            self.err_max.append(float(np.max(np.hypot(ex[ok], ey[ok]))))
        self.in_z1 += int(np.count_nonzero(rows[:, C["in_safety_zone"]] > 0.5))
        margins = rows[:, C["zmp_margin"]]
        if np.isfinite(margins).any():
            self.margin_min.append(float(np.nanmin(margins)))
        self.saturated += int(np.count_nonzero(rows[:, C["n_saturated"]] > 0))
        self.last = rows[-1].copy()
        t = rows[:, C["t"]].copy()
        self.tail.append((t, rows[:, C["fz_left"]].copy(), rows[:, C["fz_right"]].copy()))
        while self.tail[0][0][-1] < t[-1] - 1.0:  # older than the last second of any end
            self.tail.pop(0)
        self.gait = self.gait or is_gait(rows[:, C["phase"]])
        if self.keep_steps:
            for c, kept in self.cols.items():
                kept.append(rows[:, C[c]].copy())
        self.n += len(rows)
        self._steps = None

    def steps(self) -> list[dict] | None:
        """The rows of steps.csv (a gait with ``keep_steps``), else None."""
        if not (self.gait and self.keep_steps and self.n):
            return None
        if self._steps is None:
            from bipedrl.recording.steps import steps_from_columns

            self._steps = steps_from_columns({c: np.concatenate(v)
                                              for c, v in self.cols.items()})
        return self._steps

    def result(self, meta: dict[str, Any], dt: float) -> dict[str, Any]:
        """The summary row of the rows taken (see :func:`summarize`)."""
        nan = math.nan
        out: dict[str, Any] = {c: nan for c in SUMMARY_COLUMNS}
        out.update({k: meta.get(k, nan) for k in META_KEYS})
        out["fell"] = meta.get("status") == "fell"
        if not out["fell"]:
            out["fall_time_s"] = nan
        if self.n == 0 or self.last is None:
            out["duration_s"] = 0.0
            return out
        C = COL
        last = self.last
        out["duration_s"] = float(last[C["t"]] + dt)
        if self.ex2:
            out["zmp_err_rms_x"] = float(np.sqrt(np.mean(np.concatenate(self.ex2))))
            out["zmp_err_rms_y"] = float(np.sqrt(np.mean(np.concatenate(self.ey2))))
            out["zmp_err_max"] = max(self.err_max)
        out["safety_zone_fraction"] = self.in_z1 / self.n
        if self.margin_min:
            out["min_zmp_margin"] = min(self.margin_min)
        b = C["dq_1"]
        out["dq_rms_final"] = float(np.sqrt(np.mean(last[b: b + 54: 3] ** 2)))
        out["dqd_rms_final"] = float(np.sqrt(np.mean(last[b + 1: b + 54: 3] ** 2)))
        out["saturated_fraction"] = self.saturated / self.n
        t = np.concatenate([x[0] for x in self.tail])
        last_s = t >= t[-1] - 1.0 + 1e-9
        fz_l = np.concatenate([x[1] for x in self.tail])
        fz_r = np.concatenate([x[2] for x in self.tail])
        out["fz_mean_last_s"] = float(np.mean(fz_l[last_s] + fz_r[last_s]))
        steps = self.steps()
        if steps is not None:  # one definition with steps.csv and the figures
            out["impact_peak_fz"], out["impact_zmp_recovery_s"] = impact_summary(steps)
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
