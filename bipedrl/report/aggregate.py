"""A large sweep's figure: aggregates per group, not an overlay of every run.

Past :data:`AGGREGATE_OVER` runs, overlays of every run's curves (Fig. 8 / 9 / 13 / 14 with a
legend entry a run) are unreadable and cost a full parse of each run's metrics.csv (≈ 26 MB
for a 10-step walk). A sweep that large gets ``sweep_aggregate.png`` instead, drawn from the
runs' ``summary.csv`` alone (its cost is a small constant a run), one row per group — the
controller and whatever else is not a seed or a cell coordinate (:func:`group_label`):

* ZMP error RMS x and y [mm]: each run that stood a dot, the mean ± 95 % interval (Student t
  over those runs) a bar, the runs farthest from their group's mean named;
* the fraction of steps with the ZMP inside Z1, the same way;
* the outcomes: runs completed and fallen, each fall a dot at its time, the earliest named.

Slope sweeps add their survival and ZMP-error maps (:mod:`bipedrl.report.robustness`);
report.md lists the outliers by name (:func:`outliers_markdown`).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.report.robustness import ci95, controller_label  # noqa: E402
from bipedrl.report.style import controller_colour, save_figure  # noqa: E402

AGGREGATE_OVER = 8
"""A sweep with more runs than this gets aggregates instead of overlays."""
N_NAMED = 3
"""Outliers named per group and panel."""
CELL_KEYS = ("terrain.slope_x_deg", "terrain.slope_y_deg", "disturbance.test_push",
             "robot.model_error", "robot.model_mass_scale", "robot.model_inertia_scale",
             "contact.sensor_noise")
"""Override keys that place a run in a sweep's grid (not a group of their own)."""


def group_label(job: Path, controller: str) -> str:
    return controller_label(controller, job, CELL_KEYS)


def load(runs: list[Path]) -> pd.DataFrame:
    """One row per run: its summary, ``run`` (folder name) and ``group``."""
    frames = []
    for r in runs:
        df = pd.read_csv(r / "summary.csv")
        df.insert(0, "run", r.name)
        df["group"] = group_label(r, str(df["controller"].iloc[0]))
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    if df["experiment"].nunique() > 1:  # experiments swept: each its own group
        df["group"] = df["experiment"].astype(str) + ", " + df["group"]
    return df


SHORT = (("terrain.slope_x_deg=", "γ1="), ("terrain.slope_y_deg=", "γ2="),
         ("disturbance.test_push.", "push."), ("robot.model_error.", "model."),
         ("contact.sensor_noise=", "noise="))
"""Spellings of a job's overrides in a figure (report.md keeps the folder's own)."""


def _short(run: str, figure: bool = False) -> str:
    """A job folder's name without Hydra's job number and the controller override; in a
    figure, the common keys abbreviated (:data:`SHORT`)."""
    name = run.split("_", 1)[1] if run.split("_", 1)[0].isdigit() else run
    name = ",".join(p for p in name.split(",") if not p.startswith("controller="))
    for long, short in SHORT if figure else ():
        name = name.replace(long, short)
    return name


def _name(ax, text: str, x: float, y: float, k: int) -> None:
    """Outlier ``k`` of a row named beside its dot, staggered above and below so names of
    neighbouring dots do not overlap."""
    dy = (7 + 8 * (k // 2)) * (1 if k % 2 == 0 else -1)
    ax.annotate(_short(text, figure=True), (x, y), fontsize=6, xytext=(0, dy),
                textcoords="offset points", ha="center", va="bottom" if dy > 0 else "top",
                arrowprops={"arrowstyle": "-", "lw": 0.4, "color": "0.4"})


def _far(values: pd.Series, n: int) -> list[int]:
    """Index labels of the ``n`` values farthest from their mean."""
    return list((values - values.mean()).abs().sort_values(ascending=False).index[:n])


def _panel(ax, df: pd.DataFrame, groups: list[str], column: str, scale: float, offset: float,
           marker: str, label: str) -> None:
    for i, g in enumerate(groups):
        d = df[(df["group"] == g) & (df["status"] == "completed")]
        v = scale * pd.to_numeric(d[column], errors="coerce").dropna()
        if v.empty:
            continue
        y = i + offset
        c = controller_colour(str(d["controller"].iloc[0]))
        ax.plot(v.to_numpy(), np.full(len(v), y), marker, color=c, alpha=0.45, ms=4,
                label=label if i == 0 else "_nolegend_")
        m, h = ci95(v.to_numpy())
        ax.errorbar([m], [y], xerr=[[0.0 if not math.isfinite(h) else h]], fmt="|", color="k",
                    ms=14, capsize=4, lw=1.5)
        for k, j in enumerate(_far(v, N_NAMED) if len(v) > 2 else []):
            _name(ax, str(df.loc[j, "run"]), float(v[j]), y, k)


def figure(runs: list[Path], out: Path) -> Path:
    """``sweep_aggregate.png`` of the runs (each with a summary.csv) into ``out``."""
    df = load(runs)
    groups = sorted(df["group"].unique())
    h = 1.1 + 0.75 * len(groups)
    fig, axes = plt.subplots(1, 3, figsize=(16, max(3.4, h)), sharey=True)
    ys = range(len(groups))
    _panel(axes[0], df, groups, "zmp_err_rms_x", 1e3, 0.18, "o", "x")
    _panel(axes[0], df, groups, "zmp_err_rms_y", 1e3, -0.18, "s", "y")
    axes[0].set_xlabel("ZMP error RMS of the runs that stood [mm] (x: circles, y: squares)")
    axes[0].legend(fontsize=8, loc="lower right")
    _panel(axes[1], df, groups, "safety_zone_fraction", 100.0, 0.0, "o", "run")
    axes[1].set_xlabel("steps with the ZMP inside Z1 [%] (runs that stood)")
    ax = axes[2]
    for i, g in enumerate(groups):
        d = df[df["group"] == g]
        fell = d[d["status"] == "fell"]
        t = pd.to_numeric(fell["fall_time_s"], errors="coerce").dropna()
        c = controller_colour(str(d["controller"].iloc[0]))
        if len(t):
            ax.plot(t.to_numpy(), np.full(len(t), float(i)), "x", color=c, ms=6)
            for k, j in enumerate(t.sort_values().index[:N_NAMED]):
                _name(ax, str(df.loc[j, "run"]), float(t[j]), i, k)
        n_ok = int((d["status"] == "completed").sum())
        other = len(d) - n_ok - len(fell)
        ax.text(1.01, i, f"{n_ok} completed, {len(fell)} fell"
                + (f", {other} other" if other else ""), transform=ax.get_yaxis_transform(),
                va="center", fontsize=8)
    ax.set_xlabel("fall time [s] (each fall a cross)")
    for a in axes:
        a.grid(alpha=0.3)
    axes[0].set_yticks(list(ys), groups)
    axes[0].set_ylim(-0.6, len(groups) - 0.4)
    fig.suptitle(f"{len(df)} runs: mean ± 95 % interval per group (bars), each run a dot, "
                 f"the {N_NAMED} farthest from the mean and the earliest falls named")
    return save_figure(fig, out / "sweep_aggregate.png")


def outliers_markdown(runs: list[Path]) -> str:
    """Per group: the falls (earliest first) and the runs whose ZMP error RMS is farthest from
    the group's mean, by name."""
    df = load(runs)
    lines = []
    for g, d in df.groupby("group"):
        fell = d[d["status"] == "fell"].sort_values("fall_time_s")
        stood = d[d["status"] == "completed"]
        e = pd.Series(1e3 * np.hypot(stood["zmp_err_rms_x"].to_numpy(float),
                                     stood["zmp_err_rms_y"].to_numpy(float)), index=stood.index)
        m, h = ci95(e.to_numpy())
        ci = "" if not math.isfinite(m) else (f"{m:.1f} mm" if not math.isfinite(h)
                                              else f"{m:.1f} ± {h:.1f} mm")
        lines.append(f"- **{g}**: {len(stood)} of {len(d)} completed, ZMP error RMS |(x, y)| "
                     f"{ci}" if ci else f"- **{g}**: {len(stood)} of {len(d)} completed")
        far = _far(e, N_NAMED) if len(e) > 2 else []
        if far:
            lines.append("  - farthest from the mean: " + "; ".join(
                f"`{_short(str(df.loc[k, 'run']))}` {e[k]:.1f} mm" for k in far))
        if len(fell):
            lines.append("  - fell: " + "; ".join(
                f"`{_short(str(r))}` at {float(t):.2f} s"
                for r, t in zip(fell["run"], fell["fall_time_s"], strict=True)))
    return "\n".join(lines)
