"""Markdown tables of run summaries: one row per run, and mean ± std over seeds."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

KEY_COLUMNS = ["experiment", "controller", "contact", "seed", "status", "slope_x_deg",
               "slope_y_deg", "duration_s", "fall_time_s", "zmp_err_rms_x", "zmp_err_rms_y",
               "zmp_err_max", "safety_zone_fraction", "min_zmp_margin", "dq_rms_final",
               "impact_peak_fz", "step_length_m", "step_period_s", "real_time_factor"]
"""Columns of the per-run table (units: README column table; lengths m, angles deg)."""
GROUP_KEYS = ["experiment", "controller", "contact", "slope_x_deg", "slope_y_deg", "variant"]
"""A comparison group: everything but the seed (``variant``: the run's other overrides)."""
COMPARE_COLUMNS = ["duration_s", "zmp_err_rms_x", "zmp_err_rms_y", "zmp_err_max",
                   "safety_zone_fraction", "min_zmp_margin", "dq_rms_final", "dqd_rms_final",
                   "impact_peak_fz"]


ALWAYS_APART = ("seed", "experiment", "controller")
"""Override keys that never name a variant (these keys exactly; ``controller.observer_tau`` is
one): the seed (what a cell pools), the experiment and the controller (named by the label
itself). Hydra's own and the recording's (:data:`NEVER_A_VARIANT`) never do either."""


NEVER_A_VARIANT = ("hydra.", "hydra/", "recording.")
"""Override prefixes that change how a run is launched or recorded, not what it measures."""


def variant_items(job: Path, cell_keys: tuple[str, ...] = ()) -> list[str]:
    """The job's command-line overrides (``.hydra/overrides.yaml``) other than its seed, its
    experiment, its controller and the keys of its cell (``cell_keys`` and everything under
    them), sorted; none when there is no overrides file."""
    from bipedrl.report import saved

    try:
        items = [str(o) for o in saved.overrides(job)]
    except Exception:  # noqa: BLE001 - no overrides saved: no variant
        return []
    kept = []
    for o in items:
        key = o.split("=", 1)[0].lstrip("+~")
        if key in ALWAYS_APART or key.startswith(NEVER_A_VARIANT):
            continue
        if not any(key == k or key.startswith(k + ".") for k in cell_keys):
            kept.append(o.lstrip("+"))
    return sorted(kept)


def variant(job: Path, cell_keys: tuple[str, ...] = ()) -> str:
    """:func:`variant_items` joined by ``", "`` (``""``: none)."""
    return ", ".join(variant_items(job, cell_keys))


def load_summaries(runs: list[Path]) -> pd.DataFrame:
    """summary.csv of each run, with its folder name (``run``) and its :func:`variant` beside
    the group keys (``variant``: the overrides that are not its seed, experiment, controller,
    contact model or slope)."""
    frames = []
    for r in runs:
        df = pd.read_csv(r / "summary.csv")
        df.insert(0, "run", r.name)
        items = variant_items(r, ("terrain.slope_x_deg", "terrain.slope_y_deg"))
        df["variant"] = ", ".join(o for o in items if not o.startswith("contact="))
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
