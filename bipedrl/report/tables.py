"""Markdown tables of run summaries: one row per run, and mean ± std over seeds."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

KEY_COLUMNS = ["experiment", "controller", "contact", "seed", "status", "slope_x_deg",
               "slope_y_deg", "duration_s", "fall_time_s", "zmp_err_rms_x", "zmp_err_rms_y",
               "zmp_err_max", "safety_zone_fraction", "min_zmp_margin", "dq_rms_final",
               "impact_peak_fz", "step_length_m", "step_period_s", "real_time_factor"]
"""Columns of the per-run table (units: README column table; lengths m, angles deg)."""
GROUP_KEYS = ["experiment", "controller", "contact", "slope_x_deg", "slope_y_deg"]
"""A comparison group: everything but the seed."""
COMPARE_COLUMNS = ["duration_s", "zmp_err_rms_x", "zmp_err_rms_y", "zmp_err_max",
                   "safety_zone_fraction", "min_zmp_margin", "dq_rms_final", "dqd_rms_final",
                   "impact_peak_fz"]


def load_summaries(runs: list[Path]) -> pd.DataFrame:
    frames = []
    for r in runs:
        df = pd.read_csv(r / "summary.csv")
        df.insert(0, "run", r.name)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def _fmt(x: object) -> str:
    if isinstance(x, float):
        if pd.isna(x):
            return ""
        if abs(x) < 1e-12:  # rounding noise of an exact 0 (e.g. a ZMP on the polygon edge)
            return "0"
        return f"{x:.4g}"
    return str(x)


def _table(df: pd.DataFrame, cols: list[str]) -> str:
    head = "| " + " | ".join(cols) + " |"
    sep = "| " + " | ".join("---" for _ in cols) + " |"
    body = ["| " + " | ".join(_fmt(v) for v in row) + " |"
            for row in df[cols].itertuples(index=False)]
    return "\n".join([head, sep, *body])


def markdown_summary(runs: list[Path]) -> str:
    """One row per run; the key columns of summary.csv."""
    df = load_summaries(runs)
    return _table(df, ["run"] + [c for c in KEY_COLUMNS if c in df.columns])


def comparison_table(runs: list[Path]) -> str:
    """Mean ± std (sample std, n − 1) over the seeds of each group of :data:`GROUP_KEYS`, with
    the number of runs n and how many fell; empty string when no group has two runs."""
    df = load_summaries(runs)
    keys = [k for k in GROUP_KEYS if k in df.columns]
    groups = df.groupby(keys, dropna=False, sort=True)
    if groups.size().max() < 2:
        return ""
    cols = [c for c in COMPARE_COLUMNS if c in df.columns]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        row = [_fmt(k) for k in key] + [str(len(g)), str(int((g["status"] == "fell").sum()))]
        for c in cols:
            v = pd.to_numeric(g[c], errors="coerce").dropna()
            if v.empty:
                row.append("")
            elif len(v) == 1:
                row.append(f"{v.iloc[0]:.4g}")
            else:
                row.append(f"{v.mean():.4g} ± {v.std(ddof=1):.2g}")
        rows.append(row)
    head = keys + ["n", "fell"] + [f"{c} (mean ± std)" for c in cols]
    lines = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)
