"""Fig. 13 and Fig. 14 around the measured touch-down (Sect. 4.3, 5).

* Fig. 13: F_x, F_y, F_z (world axes) between the ground and the landing foot and the
  supporting foot, from the measured touch-down on; in a sweep, the runs with and without P3
  side by side (one colour per controller, P3 runs labelled);
* Fig. 14: the ZMP error in x and y with the safety-zone bounds, and the driving torques of
  ankle pitch, knee and hip pitch of the supporting and the landing leg.

Time is measured from the touch-down of :mod:`bipedrl.recording.steps` (the one definition
of steps.csv and summary.csv); the shaded band is its impact window and the marker on F_z the
``peak_fz`` of steps.csv. A single run overlays every touch-down (the one with the summary's
``impact_peak_fz`` drawn bold); a sweep draws each run at the touch-down of its
``impact_peak_fz`` (its first when no peak applies).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.recording.steps import FEET, IMPACT_WINDOW_S, steps_from_frame  # noqa: E402
from bipedrl.report.style import (  # noqa: E402
    JOINT_STYLES,
    controller_colour,
    legend_outside,
    nested_width,
    save_figure,
)

LEG_JOINTS = (("ankle pitch", 2), ("knee", 3), ("hip pitch", 4))
"""(name, paper joint number on the support leg) of the torques drawn; the swing leg's is +6."""


@dataclass
class RunCurves:
    """One run as the figures need it."""

    label: str
    controller: str
    m: pd.DataFrame
    z1_margin: float = 0.025


def _paper_side(m: pd.DataFrame) -> np.ndarray:
    """(n,) the leg the paper numbering follows at each row: the last measured single support
    (held through double support; before the first, the first one that comes)."""
    sup = m["support"].to_numpy().astype(str)
    single = [s for s in sup if s in FEET]
    last = single[0] if single else "left"
    out = np.empty(len(sup), dtype=object)
    for k, s in enumerate(sup):
        if s in FEET:
            last = s
        out[k] = last
    return out.astype(str)


def leg_torque(m: pd.DataFrame, foot: str, joint: int) -> np.ndarray:
    """(n,) torque of paper joint ``joint`` (1–6 numbering) of the leg ``foot``, N·m, whichever
    numbering (support or swing leg) that leg has at each row."""
    side = _paper_side(m)
    own, other = m[f"tau_{joint}"].to_numpy(), m[f"tau_{joint + 6}"].to_numpy()
    return np.where(side == foot, own, other)


def _force(m: pd.DataFrame, foot: str, ax: str) -> np.ndarray:
    col = f"F{ax}_{foot}"
    if col in m:
        return m[col].to_numpy()
    return m[f"fz_{foot}"].to_numpy() if ax == "z" else np.full(len(m), np.nan)


def _events(run: RunCurves, single: bool) -> list[tuple[dict, bool]]:
    """(steps.csv row, bold) of the touch-downs to draw."""
    steps = steps_from_frame(run.m)
    if not steps:
        return []
    peaks = [s["peak_fz"] for s in steps]
    finite = [p for p in peaks if math.isfinite(p)]
    best = peaks.index(max(finite)) if finite else 0
    if single:
        return [(s, i == best) for i, s in enumerate(steps)]
    return [(steps[best], True)]


def impact_figures(runs: list[RunCurves], figs: Path, before: float = 0.05,
                   after: float = 0.25) -> list[Path]:
    """Write ``fig13_impact_force.png`` and ``fig14_impact_zmp.png`` (nothing when no run has a
    touch-down); returns the written paths."""
    single = len(runs) == 1
    drawn = [(r, _events(r, single)) for r in runs]
    missing = [r.controller for r, ev in drawn if not ev]
    drawn = [(r, ev) for r, ev in drawn if ev]
    if not drawn:
        return []
    f13, ax13 = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    f14, ax14 = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    for n_run, (r, events) in enumerate(drawn):
        c = controller_colour(r.controller)
        t = r.m["t"].to_numpy()
        ex, ey = r.m["zmp_err_x"].to_numpy(), r.m["zmp_err_y"].to_numpy()
        other_labelled = False
        for s, bold in events:
            t0, land = s["t_touchdown_s"], s["foot"]
            supp = FEET[1 - FEET.index(land)]
            w = (t >= t0 - before) & (t <= t0 + after)
            tt = 1e3 * (t[w] - t0)
            lw, alpha = (nested_width(n_run, len(drawn)), 1.0) if bold else (0.7, 0.45)
            label = r.label
            if single:
                label = f"step {s['step']}, {land} foot, at {t0:.3f} s"
                if not bold:
                    label = "_nolegend_" if other_labelled else "other touch-downs"
                    other_labelled = True
            for row, foot in ((0, land), (1, supp)):
                for col, axis in enumerate("xyz"):
                    ax13[row, col].plot(tt, _force(r.m, foot, axis)[w], color=c, lw=lw,
                                        alpha=alpha, label=label if (row, col) == (0, 2)
                                        else "_nolegend_")
            if bold and math.isfinite(s["peak_fz"]):
                ax13[0, 2].plot(1e3 * s["t_peak_after_s"], s["peak_fz"], "v", color=c, ms=7,
                                mec="k", label=f"peak_fz {s['peak_fz']:.0f} N")
            if not bold:
                continue
            ax14[0].plot(tt, 1e3 * ex[w], color=c, lw=lw, label=r.label)
            ax14[1].plot(tt, 1e3 * ey[w], color=c, lw=lw, label="_nolegend_")
            for (name, num), ls in zip(LEG_JOINTS, JOINT_STYLES, strict=True):
                ax14[2].plot(tt, leg_torque(r.m, supp, num)[w], color=c, ls=ls, lw=1.1,
                             label=name if r is drawn[0][0] else "_nolegend_")
                ax14[3].plot(tt, leg_torque(r.m, land, num)[w], color=c, ls=ls, lw=1.1,
                             label="_nolegend_")
            if single:
                from bipedrl.report.phases import z1_error_bounds

                for i, axis in enumerate("xy"):
                    b = z1_error_bounds(r.m, r.z1_margin, axis)[w]
                    ax14[i].plot(tt, 1e3 * b[:, 0], color="tab:green", ls=":", lw=1.2,
                                 label="Z1 bound" if i == 0 else "_nolegend_")
                    ax14[i].plot(tt, 1e3 * b[:, 1], color="tab:green", ls=":", lw=1.2)
    for a in (*ax13.ravel(), *ax14):
        a.axvspan(0.0, 1e3 * IMPACT_WINDOW_S, color="0.88", lw=0, zorder=0)
        a.axvline(0.0, color="k", lw=0.8)
        a.grid(alpha=0.3)
    for col, axis in enumerate("xyz"):
        ax13[0, col].set_title(f"F_{axis}")
        ax13[1, col].set_xlabel("t − measured touch-down [ms]")
    ax13[0, 0].set_ylabel("landing foot [N]")
    ax13[1, 0].set_ylabel("supporting foot [N]")
    ax13[0, 0].plot([], [], color="0.75", lw=6, label=f"impact window ({1e3 * IMPACT_WINDOW_S:g}"
                                                      " ms, steps.csv peak_fz)")
    h, lab = [], []
    for a in (ax13[0, 0], ax13[0, 2]):
        hh, ll = a.get_legend_handles_labels()
        h += hh
        lab += ll
    f13.legend(h, lab, loc="upper left", bbox_to_anchor=(1.0, 0.93), fontsize=8)
    what = "every touch-down of the run" if single else "each run at its largest peak_fz"
    note = f"; no touch-down recorded: {', '.join(missing)}" if missing else ""
    note14 = f"\n(no touch-down recorded: {', '.join(missing)})" if missing else ""
    f13.suptitle("Fig. 13: ground reaction force (world x, y, z) on the landing and the "
                 f"supporting foot\n({what}{note})")
    ax14[0].set_ylabel("ZMP error x [mm]")
    ax14[1].set_ylabel("ZMP error y [mm]")
    ax14[2].set_ylabel("supporting leg τ [N·m]")
    ax14[3].set_ylabel("landing leg τ [N·m]")
    ax14[3].set_xlabel("t − measured touch-down [ms]")
    legend_outside(ax14[0])
    legend_outside(ax14[2], title="joint")
    f14.suptitle("Fig. 14: ZMP deviation at the strike of the landing foot, and the driving "
                 f"torques{note14}")
    return [save_figure(f13, figs / "fig13_impact_force.png"),
            save_figure(f14, figs / "fig14_impact_zmp.png")]
