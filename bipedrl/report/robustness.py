"""Robustness maps of a sweep over slopes (issue 13): how far each controller holds.

For a sweep whose jobs vary ``terrain.slope_x_deg`` (γ1) and ``terrain.slope_y_deg`` (γ2)
(``bipedrl run -m experiment=robust_slopes controller=tracking,hybrid``), per controller:

* ``robust_slopes_survival.png`` — the fraction of seeds that did not fall, per (γ1, γ2) cell;
* ``robust_slopes_zmp.png`` — the ZMP error RMS |(x, y)| of the runs that did not fall, mm
  (mean over those seeds; a cell where every seed fell is blank);
* a table in report.md: cells survived by every seed, runs survived, and the ZMP error RMS as
  mean ± 95 % confidence interval (Student t over the seeds) of each controller.

Falls are the data here, so jobs that fell are counted, never dropped; jobs that ended with
``error``, ``interrupted`` or ``diverged`` or left no summary are listed apart and enter no
number. Only the report reads this: it needs nothing but the sweep folder.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.report.style import DPI  # noqa: E402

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
        rows.append({"job": j.name, "controller": s["controller"],
                     "slope_x_deg": float(s["slope_x_deg"]),
                     "slope_y_deg": float(s["slope_y_deg"]), "seed": s["seed"],
                     "status": s["status"],
                     "zmp_err_rms": math.hypot(float(s["zmp_err_rms_x"]),
                                               float(s["zmp_err_rms_y"]))})
    return pd.DataFrame(rows)


def push_table(jobs: list[Path]) -> pd.DataFrame:
    """One row per job with a summary: controller, the grid push (impulse N·s, direction,
    phase) from its saved config, and the status."""
    from omegaconf import OmegaConf

    rows = []
    for j in jobs:
        try:
            s = pd.read_csv(j / "summary.csv").iloc[0]
            push = OmegaConf.load(j / ".hydra" / "config.yaml").disturbance.test_push
        except Exception:  # noqa: BLE001 - no summary or config: the load module's warning
            continue
        rows.append({"job": j.name, "controller": s["controller"], "status": s["status"],
                     "impulse": float(push.impulse), "direction": str(push.direction),
                     "phase": float(push.phase)})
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
    bad = df[~df["status"].isin(COUNTED)]
    if len(bad):
        lines += ["", "Jobs that ended without an outcome (not counted): "
                  + ", ".join(f"`{r.job}` ({r.status})" for r in bad.itertuples())]
    return "\n".join(lines)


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
            ax.set_title(c)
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
    bad = df[~df["status"].isin(COUNTED)]
    if len(bad):
        lines += ["", "Jobs that ended without an outcome (not counted): "
                  + ", ".join(f"`{r.job}` ({r.status})" for r in bad.itertuples())]
    return "\n".join(lines)
