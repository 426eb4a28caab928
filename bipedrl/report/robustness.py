"""Robustness tables and maps of the sweeps of issue 13: how far each controller holds.

For a sweep whose jobs vary ``terrain.slope_x_deg`` (γ1) and ``terrain.slope_y_deg`` (γ2)
(``bipedrl run -m experiment=robust_slopes controller=tracking,hybrid``), per controller:

* ``robust_slopes_survival.png`` — the fraction of seeds that did not fall, per (γ1, γ2) cell;
* ``robust_slopes_zmp.png`` — the ZMP error RMS |(x, y)| of the runs that did not fall, mm
  (mean over those seeds; a cell where every seed fell is blank);
* a table in report.md: cells survived by every seed, runs survived, and the ZMP error RMS as
  mean ± 95 % confidence interval (Student t over the seeds) of each controller.

For a push sweep (``robust_push``): the largest impulse survived per controller, direction and
phase (:func:`push_markdown`). For a sweep over model error and sensor noise
(``robust_model``): per controller and cell (the per-group mass and inertia factors of the
controller's model, the sensor noise σ), the runs without a fall, the fall time and the ZMP
error RMS x / y (:func:`model_markdown`).

Jobs that differ in an override other than their seed and their cell's own coordinates (e.g.
``controller.observer_tau=0,0.05`` swept beside the model errors) are told apart: the
controller's label carries those overrides (:func:`variant`), so they are never pooled as if
they were seeds.

Falls are the data here, so jobs that fell are counted, never dropped; jobs that ended with
``error``, ``interrupted`` or ``diverged`` or left no summary are listed apart and enter no
number. Only the report reads this: it needs nothing but the sweep folder.
"""

from __future__ import annotations

import contextlib
import math
import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.report import saved  # noqa: E402
from bipedrl.report.style import DPI  # noqa: E402
from bipedrl.report.tables import variant  # noqa: E402

SLOPE_KEYS = ("terrain.slope_x_deg", "terrain.slope_y_deg")
PUSH_KEYS = ("disturbance.test_push",)
MODEL_KEYS = ("robot.model_error", "robot.model_mass_scale", "robot.model_inertia_scale",
              "contact.sensor_noise")

COUNTED = ("completed", "fell")
"""Statuses that are outcomes of the experiment (a fall is one); the others are failures."""
_T975 = [12.71, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
         2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
         2.060, 2.056, 2.052, 2.048, 2.045, 2.042]
"""Student t quantile 0.975 for 1..30 degrees of freedom (1.96 beyond)."""


def ci95(x: np.ndarray) -> tuple[float, float]:
    """(mean, half-width of the 95 % confidence interval of the mean); nan half-width for n < 2."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), math.nan
    t = _T975[len(x) - 2] if len(x) - 1 <= len(_T975) else 1.96
    return float(x.mean()), float(t * x.std(ddof=1) / math.sqrt(len(x)))


def controller_label(controller: str, job: Path, cell_keys: tuple[str, ...]) -> str:
    """``controller``, followed by the job's :func:`variant` in parentheses where it has one."""
    v = variant(job, cell_keys)
    return f"{controller} ({v})" if v else str(controller)


def slope_table(jobs: list[Path]) -> pd.DataFrame:
    """One row per job with a summary: controller, γ1, γ2, seed, status, |ZMP error| RMS."""
    rows = []
    for j in jobs:
        p = j / "summary.csv"
        if not p.is_file():
            continue
        try:
            s = pd.read_csv(p).iloc[0]
        except Exception:  # noqa: BLE001 - a damaged summary is the load module's warning
            continue
        rows.append({"job": j.name, "controller": controller_label(s["controller"], j, SLOPE_KEYS),
                     "slope_x_deg": float(s["slope_x_deg"]),
                     "slope_y_deg": float(s["slope_y_deg"]), "seed": s["seed"],
                     "status": s["status"],
                     "zmp_err_rms": math.hypot(float(s["zmp_err_rms_x"]),
                                               float(s["zmp_err_rms_y"]))})
    return pd.DataFrame(rows)


def _saved(job: Path) -> tuple[pd.Series | None, Any]:
    """(summary row or None, saved config or None) of a job folder; unreadable = None (the
    load module warns about it)."""
    summary = cfg = None
    with contextlib.suppress(Exception):
        summary = pd.read_csv(job / "summary.csv").iloc[0]
    with contextlib.suppress(Exception):
        cfg = saved.config(job)
    return summary, cfg


def not_counted(df: pd.DataFrame) -> list[str]:
    """The report lines naming the jobs of ``df`` whose status is no outcome (``error``,
    ``interrupted``, ``diverged``, ``missing``): they enter no number."""
    bad = df[~df["status"].isin(COUNTED)]
    if not len(bad):
        return []
    return ["", "Jobs that ended without an outcome (not counted): "
            + ", ".join(f"`{r.job}` ({r.status})" for r in bad.itertuples())]


def push_table(jobs: list[Path]) -> pd.DataFrame:
    """One row per job with a summary: controller, the grid push (impulse N·s, direction,
    phase) from its saved config, and the status."""
    rows = []
    for j in jobs:
        s, cfg = _saved(j)
        if s is None or cfg is None:
            continue
        push = cfg.disturbance.test_push
        name = controller_label(s["controller"], j, PUSH_KEYS)
        rows.append({"job": j.name, "controller": name,
                     "status": s["status"], "impulse": float(push.impulse),
                     "direction": str(push.direction), "phase": float(push.phase)})
    return pd.DataFrame(rows)


def is_push_sweep(df: pd.DataFrame) -> bool:
    return len(df) > 1 and df["impulse"].nunique() > 1


def push_markdown(df: pd.DataFrame) -> str:
    """The largest impulse survived (no fall) per controller, direction and phase: the largest
    grid value up to which every impulse of that cell was survived ("< x": the smallest, x,
    already fell; "≥ x": none fell)."""
    ok = df[df["status"].isin(COUNTED)]
    phases = sorted(ok["phase"].unique())
    lines = ["| controller | direction | " + " | ".join(f"phase {p:g}" for p in phases) + " |",
             "| --- | --- | " + " | ".join("---" for _ in phases) + " |"]
    for (c, d), g in ok.groupby(["controller", "direction"]):
        cells = []
        for p in phases:
            h = g[g["phase"] == p].sort_values("impulse")
            if h.empty:
                cells.append("")
                continue
            fell = (h["status"] == "fell").to_numpy()
            imp = h["impulse"].to_numpy()
            if not fell.any():
                cells.append(f"≥ {imp[-1]:g} N·s")
            elif fell[0]:
                cells.append("falls unpushed" if imp[0] == 0 else f"< {imp[0]:g} N·s")
            else:
                cells.append(f"{imp[int(np.argmax(fell)) - 1]:g} N·s")
        lines.append(f"| {c} | {d} | " + " | ".join(cells) + " |")
    return "\n".join(lines + not_counted(df))


def is_slope_sweep(df: pd.DataFrame) -> bool:
    return len(df) > 1 and (df["slope_x_deg"].nunique() > 1 or df["slope_y_deg"].nunique() > 1)


def maps(df: pd.DataFrame, out: Path) -> list[Path]:
    """The survival and ZMP-error maps, one panel per controller, into ``out``."""
    ok = df[df["status"].isin(COUNTED)]
    ctrls = sorted(ok["controller"].unique())
    gx = sorted(ok["slope_x_deg"].unique())
    gy = sorted(ok["slope_y_deg"].unique())
    paths = []
    for what, title, cmap, unit in (("survival", "fraction of seeds without a fall", "RdYlGn",
                                     ""), ("zmp", "ZMP error RMS of the runs that stood",
                                           "viridis_r", " [mm]")):
        grids = {}
        for c in ctrls:
            grid = np.full((len(gy), len(gx)), np.nan)
            g = ok[ok["controller"] == c]
            for (x, y), cell in g.groupby(["slope_x_deg", "slope_y_deg"]):
                stood = cell[cell["status"] == "completed"]
                v = (len(stood) / len(cell) if what == "survival"
                     else (1e3 * stood["zmp_err_rms"].mean() if len(stood) else np.nan))
                grid[gy.index(y), gx.index(x)] = v
            grids[c] = grid
        top = max((float(np.nanmax(g)) for g in grids.values() if np.isfinite(g).any()),
                  default=1.0)
        kw = {"vmin": 0.0, "vmax": 1.0 if what == "survival" else max(top, 1e-6)}
        fig, axes = plt.subplots(1, len(ctrls), figsize=(3.6 * len(ctrls), 3.6),
                                 squeeze=False)
        im = None
        for ax, c in zip(axes[0], ctrls, strict=True):
            grid = grids[c]
            im = ax.imshow(grid, origin="lower", cmap=cmap, aspect="auto", **kw)
            for i in range(len(gy)):
                for k in range(len(gx)):
                    if np.isfinite(grid[i, k]):
                        dark = what == "zmp" and grid[i, k] > 0.6 * kw["vmax"]
                        ax.text(k, i, f"{grid[i, k]:.2g}" if what == "survival"
                                else f"{grid[i, k]:.0f}", ha="center", va="center", fontsize=7,
                                color="w" if dark else "k")
            ax.set_xticks(range(len(gx)), [f"{x:g}" for x in gx])
            ax.set_yticks(range(len(gy)), [f"{y:g}" for y in gy])
            ax.set_xlabel("γ1 = slope_x [deg]")
            ax.set_ylabel("γ2 = slope_y [deg]")
            lines = str(c).replace(" (", "\n(", 1).split("\n")  # the variant on its own lines
            ax.set_title("\n".join(w for ln in lines for w in textwrap.wrap(ln, 36)), fontsize=9)
        fig.suptitle(f"Robustness over slopes: {title}{unit} (one scale for all panels)")
        fig.tight_layout()
        if im is not None:  # its own axis right of the panels, after the layout
            fig.subplots_adjust(right=0.86)
            fig.colorbar(im, cax=fig.add_axes((0.89, 0.15, 0.02, 0.68)), label=title + unit)
        path = out / f"robust_slopes_{what}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=DPI, bbox_inches="tight")
        plt.close(fig)
        paths.append(path)
    return paths


def markdown(df: pd.DataFrame) -> str:
    """The robustness table of report.md, and the jobs that enter no number."""
    ok = df[df["status"].isin(COUNTED)]
    lines = ["| controller | cells survived by every seed | runs without a fall | ZMP error RMS "
             "of those (mean ± 95 % CI) |", "| --- | --- | --- | --- |"]
    for c, g in ok.groupby("controller"):
        cells = g.groupby(["slope_x_deg", "slope_y_deg"])["status"].apply(
            lambda s: bool((s == "completed").all()))
        stood = g[g["status"] == "completed"]
        m, h = ci95(1e3 * stood["zmp_err_rms"].to_numpy())
        err = "" if not math.isfinite(m) else (f"{m:.1f} mm" if not math.isfinite(h)
                                               else f"{m:.1f} ± {h:.1f} mm")
        lines.append(f"| {c} | {int(cells.sum())} / {len(cells)} | {len(stood)} / {len(g)} | "
                     f"{err} |")
    return "\n".join(lines + not_counted(df))


MODEL_GROUPS = ("trunk", "legs", "arms")
"""The link groups of ``robot.model_error``, in the order the table names them."""


def _model_cell(cfg: Any) -> tuple[tuple, str]:
    """(sort key, label) of a job's model error: the factors of the controller's model that
    differ from 1, e.g. ``trunk mass ×0.8`` (``exact``: none). The key orders the exact model
    first, then one factor changed (trunk, legs, arms; smaller factor first), then more."""
    r = cfg.robot
    named = [("all masses", float(r.model_mass_scale)),
             ("all inertias", float(r.model_inertia_scale))]
    named += [(f"{g} {q}", float(r.model_error[g][q])) for g in MODEL_GROUPS
              for q in ("mass", "inertia")]
    off = tuple(i for i, (_, f) in enumerate(named) if f != 1.0)
    label = ", ".join(f"{named[i][0]} ×{named[i][1]:g}" for i in off) or "exact"
    return (len(off), off, tuple(f for _, f in named)), label


def model_table(jobs: list[Path]) -> pd.DataFrame:
    """One row per job: controller, model-error cell (label and sort key), sensor noise σ (N),
    seed, status (``missing`` without a summary), fall time (s), ZMP error RMS x, y (m)."""
    rows = []
    for j in jobs:
        s, cfg = _saved(j)
        if cfg is None:
            continue  # not a run of this code (no saved config): nothing to place in a cell
        key, label = _model_cell(cfg)
        row = {"job": j.name, "controller": str(cfg.controller.name), "cell": label,
               "cell_key": key, "sensor_noise": float(cfg.contact.sensor_noise),
               "seed": int(cfg.seed), "status": "missing", "fall_time_s": math.nan,
               "zmp_err_rms_x": math.nan, "zmp_err_rms_y": math.nan}
        if s is not None:
            row.update(controller=str(s["controller"]), status=str(s["status"]),
                       **{k: float(s[k]) for k in ("fall_time_s", "zmp_err_rms_x",
                                                   "zmp_err_rms_y")})
        row["controller"] = controller_label(str(row["controller"]), j, MODEL_KEYS)
        rows.append(row)
    return pd.DataFrame(rows)


def is_model_sweep(df: pd.DataFrame) -> bool:
    return len(df) > 1 and (df["cell"].nunique() > 1 or df["sensor_noise"].nunique() > 1)


def _mean_ci(x: np.ndarray, fmt: str, unit: str) -> str:
    """``mean ± half-width unit`` over seeds (the mean alone for one value; empty for none)."""
    m, h = ci95(x)
    if not math.isfinite(m):
        return ""
    return f"{m:{fmt}} {unit}" if not math.isfinite(h) else f"{m:{fmt}} ± {h:{fmt}} {unit}"


def model_markdown(df: pd.DataFrame) -> str:
    """The model-error table of report.md: per controller and cell (model error, sensor noise
    σ), the runs without a fall (yes / no for one seed, k / n over seeds), the fall time of
    those that fell and the ZMP error RMS x / y of every counted run (up to the fall where it
    fell), as mean ± 95 % CI over seeds where there are several. Jobs without an outcome are
    named below the table and enter no number."""
    ok = df[df["status"].isin(COUNTED)]
    lines = ["| controller | model error | sensor noise | no fall | fall time | ZMP error RMS x "
             "| ZMP error RMS y |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for c, g in ok.groupby("controller", sort=True):
        cells = sorted(g.groupby(["cell", "sensor_noise"]),
                       key=lambda kv: (kv[1]["cell_key"].iloc[0], kv[0][1]))
        for (label, noise), cell in cells:
            fell = cell[cell["status"] == "fell"]
            n, k = len(cell), len(cell) - len(fell)
            stood = ("yes" if k else "no") if n == 1 else f"{k} / {n}"
            t = _mean_ci(fell["fall_time_s"].to_numpy(), ".2f", "s")
            if len(fell) and n > 1:
                t += f" ({len(fell)} fell)"
            ex, ey = (_mean_ci(1e3 * cell[a].to_numpy(), ".1f", "mm")
                      for a in ("zmp_err_rms_x", "zmp_err_rms_y"))
            lines.append(f"| {c} | {label} | {noise:g} N | {stood} | {t or '—'} | {ex} | {ey} |")
    return "\n".join(lines + not_counted(df))
