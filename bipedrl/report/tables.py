"""Comparison tables of run summaries (markdown)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

KEY_COLUMNS = ["experiment", "controller", "contact", "seed", "status", "slope_x_deg",
               "slope_y_deg", "duration_s", "fall_time_s", "zmp_err_rms_x", "zmp_err_rms_y",
               "zmp_err_max", "safety_zone_fraction", "min_zmp_margin", "dq_rms_final",
               "real_time_factor"]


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
        return f"{x:.4g}"
    return str(x)


def markdown_summary(runs: list[Path]) -> str:
    """One row per run; the key columns of summary.csv."""
    df = load_summaries(runs)
    cols = ["run"] + [c for c in KEY_COLUMNS if c in df.columns]
    head = "| " + " | ".join(cols) + " |"
    sep = "| " + " | ".join("---" for _ in cols) + " |"
    body = ["| " + " | ".join(_fmt(v) for v in row) + " |" for row in df[cols].itertuples(
        index=False)]
    return "\n".join([head, sep, *body])
