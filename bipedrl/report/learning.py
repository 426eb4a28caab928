"""Learning figures of a run folder with ``learning.csv`` (issue 6, Sect. 4.2, Fig. 12).

* ``figures/learning_curve.png``: per episode, the RMS ZMP error (total, x, y), the fraction of
  steps with the penalty R = 1, and the mean SAM σ (eq. 8) with the mean |R̂|;
* ``figures/fig12_internal_reinforcement.png``: R̂ over time within the first and the last
  episode (from ``episode_first.csv`` / ``episode_last.csv``), as Fig. 12 of the paper, with σ;
* ``figures/learning_steps.png`` (walks, from ``learning_steps.csv``): per step of the walk,
  the ZMP error RMS in single and double support, the mean |R̂| and the mean σ, for the first
  and the last episode (online learning within one walk: one episode), falls marked.

Reads only the run folder.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from bipedrl.report.style import save_figure


def learning_figures(run_dir: str | Path) -> list[Path]:
    """Draw the learning figures of ``run_dir`` into ``run_dir/figures``; returns their paths
    (empty when the folder has no ``learning.csv``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run = Path(run_dir)
    if not (run / "learning.csv").exists():
        return []
    fig_dir = run / "figures"
    fig_dir.mkdir(exist_ok=True)
    L = pd.read_csv(run / "learning.csv")
    out: list[Path] = []

    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    ep = L["episode"]
    ax[0].plot(ep, 1e3 * L["zmp_err_rms"], "k-o", ms=3, label="|ZMP error| RMS")
    ax[0].plot(ep, 1e3 * L["zmp_err_rms_x"], "C0-", label="x")
    ax[0].plot(ep, 1e3 * L["zmp_err_rms_y"], "C1-", label="y")
    if "status" in L:
        fell = L["status"] == "fell"
        if fell.any():
            ax[0].plot(ep[fell], 1e3 * L["zmp_err_rms"][fell], "rx", ms=7, label="fell")
    ax[0].set_ylabel("ZMP error RMS [mm]")
    ax[0].legend(fontsize=8)
    ax[1].plot(ep, L["r_fraction"], "C3-o", ms=3)
    ax[1].set_ylabel("fraction of steps R = 1")
    ax[1].set_ylim(-0.05, 1.05)
    ax[2].plot(ep, L["sigma_mean"], "C2-o", ms=3, label="mean σ [N·m]")
    ax[2].set_ylabel("SAM σ [N·m]")
    if "r_hat_abs_mean" in L:
        tw = ax[2].twinx()
        tw.plot(ep, L["r_hat_abs_mean"], "C4--", label="mean |R̂|")
        tw.set_ylabel("mean |R̂|", color="C4")
    ax[2].set_xlabel("episode")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle("Learning curve")
    p = save_figure(fig, fig_dir / "learning_curve.png")
    out.append(p)

    if (run / "learning_steps.csv").exists():
        steps_png = _steps_figure(plt, pd.read_csv(run / "learning_steps.csv"), fig_dir)
        if steps_png is not None:
            out.append(steps_png)

    files = [(name, run / f"episode_{name}.csv") for name in ("first", "last")]
    traces = [(n, pd.read_csv(f)) for n, f in files if f.exists()]
    if any(T["R_hat"].notna().any() for _, T in traces):  # Fig. 12 only where a learner ran
        fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
        for (name, T), c in zip(traces, ("C0", "C3"), strict=False):
            ax[0].plot(T["t"], T["R_hat"], c, lw=1, label=f"{name} episode")
            ax[1].plot(T["t"], T["sigma"], c, lw=1, label=f"{name} episode")
        ax[0].set_ylabel("internal reinforcement R̂")
        ax[1].set_ylabel("SAM σ [N·m]")
        ax[1].set_xlabel("t [s]")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=8)
        fig.suptitle("Fig. 12: internal reinforcement within an episode, first vs last")
        p = save_figure(fig, fig_dir / "fig12_internal_reinforcement.png")
        out.append(p)
    return out


def _steps_figure(plt, S: pd.DataFrame, fig_dir: Path) -> Path | None:
    """``learning_steps.png`` of the rows of ``learning_steps.csv`` (None when it has none)."""
    if S.empty:
        return None
    eps = sorted(S["episode"].unique())
    shown = [eps[0]] if len(eps) == 1 else [eps[0], eps[-1]]
    fig, ax = plt.subplots(3, 1, figsize=(7, 7), sharex=True)
    for e, c in zip(shown, ("C0", "C3"), strict=False):
        E = S[S["episode"] == e]
        name = f"episode {int(e) + 1}"
        ax[0].plot(E["step"], 1e3 * E["zmp_err_rms_ssp"], f"{c}-o", ms=3,
                   label=f"single support, {name}")
        ax[0].plot(E["step"], 1e3 * E["zmp_err_rms_dsp"], f"{c}--s", ms=3,
                   label=f"double support, {name}")
        ax[1].plot(E["step"], E["r_hat_abs_mean"], f"{c}-o", ms=3, label=name)
        ax[2].plot(E["step"], E["sigma_mean"], f"{c}-o", ms=3, label=name)
        fell = E[E["fell"].astype(bool)]
        if len(fell):
            ax[0].plot(fell["step"], 1e3 * fell["zmp_err_rms_ssp"].fillna(0.0), "rx", ms=9,
                       label=f"fell, {name}")
    ax[0].set_ylabel("ZMP error RMS [mm]")
    ax[1].set_ylabel("mean |R̂| [-]")
    ax[2].set_ylabel("mean SAM σ [N·m]")
    ax[2].set_xlabel("step of the walk (from its touch-down to the next)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle("Learning through the steps of a walk")
    return save_figure(fig, fig_dir / "learning_steps.png")
