"""The learning curve of ``bipedrl train`` runs (issue 28): return and ZMP error RMS against
env steps, each seed's curve and, per algorithm (``ppo``, ``sac``, ``garic``: summary.csv's
``algo``), the mean ± spread over its seeds, so GARIC's curve and a policy's share one plot.

``figures/residual_learning_curve.png`` from one or more train run folders (their
``learning.csv``: :data:`bipedrl.learn.train.LEARNING_CURVE_COLUMNS`). Reads only the run
folders.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from bipedrl.report.style import save_figure


def is_train_run(run_dir: str | Path) -> bool:
    """A ``bipedrl train`` folder: its learning.csv counts env steps (not episodes)."""
    f = Path(run_dir) / "learning.csv"
    return f.is_file() and "env_steps" in pd.read_csv(f, nrows=0).columns


def algo_of(run_dir: Path) -> str:
    """The algorithm a train folder ran (its summary.csv; ``policy`` before it is written)."""
    f = run_dir / "summary.csv"
    if f.is_file():
        s = pd.read_csv(f, nrows=1)
        if "algo" in s.columns and len(s):
            return str(s["algo"].iloc[0])
    return "policy"


def residual_learning_figure(run_dirs: list[str | Path], out: str | Path,
                             hybrid_zmp_rms: float | None = None) -> Path:
    """Draw the curves of ``run_dirs`` into the PNG ``out``; ``hybrid_zmp_rms`` (m): the
    hybrid controller's ZMP error RMS on the same evaluation episodes, drawn as a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[str, list[tuple[str, pd.DataFrame]]] = {}
    for d in map(Path, run_dirs):
        groups.setdefault(algo_of(d), []).append((d.name, pd.read_csv(d / "learning.csv")))
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for g, (algo, curves) in enumerate(sorted(groups.items())):
        color = f"C{g}"
        for name, c in curves:
            ax[0].plot(c["env_steps"], c["return_mean"], color=color, alpha=0.35, lw=1,
                       label=f"{algo} {name}" if len(curves) == 1 else None)
            ax[1].plot(c["env_steps"], 1e3 * c["zmp_err_rms"], color=color, alpha=0.35, lw=1)
        n = min(len(c) for _, c in curves)
        if len(curves) > 1 and n > 0:
            steps = np.mean([c["env_steps"].to_numpy()[:n] for _, c in curves], axis=0)
            for i, col, k in ((0, "return_mean", 1.0), (1, "zmp_err_rms", 1e3)):
                Y = np.array([k * c[col].to_numpy()[:n] for _, c in curves])
                m, s = Y.mean(axis=0), Y.std(axis=0)
                ax[i].plot(steps, m, color=color, lw=2,
                           label=f"{algo}: mean of {len(curves)} seeds" if i == 0 else None)
                ax[i].fill_between(steps, m - s, m + s, color=color, alpha=0.15)
    if hybrid_zmp_rms is not None:
        ax[1].axhline(1e3 * hybrid_zmp_rms, color="tab:red", ls="--", label="hybrid")
        ax[1].legend(fontsize=8)
    ax[0].set_ylabel("evaluation return")
    ax[1].set_ylabel("ZMP error RMS (mm)")
    ax[1].set_xlabel("env steps (50 Hz)")
    ax[0].legend(fontsize=8)
    ax[0].set_title("learning curves on the same episodes (evaluation: deterministic / frozen)")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, out)
    return out
