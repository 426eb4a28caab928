"""Figures of one run, and overlays across a sweep. Paper figures are named fig06…fig14."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.robot.joints import URDF_JOINTS  # noqa: E402

LEG_KINDS = ("hip_roll", "hip_yaw", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def _save(fig: plt.Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _label(folder: Path) -> str:
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    return f"{s['controller']} (seed {s['seed']}, {s['status']})"


def joints_figure(m: pd.DataFrame, path: Path) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, side in zip(axes[:2], ("left", "right"), strict=True):
        for kind in LEG_KINDS:
            ax.plot(m["t"], m[f"q_{side}_{kind}"], label=kind)
        ax.set_ylabel(f"{side} leg q [rad]")
        ax.legend(ncol=3, fontsize=7)
        ax.grid(alpha=0.3)
    for name in URDF_JOINTS[12:]:
        axes[2].plot(m["t"], m[f"q_{name}"], label=name)
    axes[2].set_ylabel("trunk, arms q [rad]")
    axes[2].legend(ncol=3, fontsize=7)
    axes[2].grid(alpha=0.3)
    axes[2].set_xlabel("t [s]")
    return _save(fig, path)


def sole_forces_figure(m: pd.DataFrame, path: Path, mass: float | None = None) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, side in zip(axes[:2], ("left", "right"), strict=True):
        for k in range(1, 5):
            ax.plot(m["t"], m[f"F{k}_{side}"], label=f"F{k}")
        ax.set_ylabel(f"{side} sole [N]")
        ax.legend(ncol=4, fontsize=8)
        ax.grid(alpha=0.3)
    axes[2].plot(m["t"], m["fz_left"], label="left")
    axes[2].plot(m["t"], m["fz_right"], label="right")
    axes[2].plot(m["t"], m["fz_left"] + m["fz_right"], "k", label="sum")
    if mass:
        axes[2].axhline(mass * 9.81, color="r", ls="--", lw=0.8, label="m·g")
    axes[2].set_ylabel("normal force [N]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(ncol=4, fontsize=8)
    axes[2].grid(alpha=0.3)
    return _save(fig, path)


def zmp_figure(m: pd.DataFrame, path: Path) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    axes[0].plot(m["t"], m["zmp_x"], label="ZMP x")
    axes[0].plot(m["t"], m["com_x"], "--", label="COM x")
    axes[0].plot(m["t"], m["zmp_y"], label="ZMP y")
    axes[0].plot(m["t"], m["com_y"], "--", label="COM y")
    axes[0].set_ylabel("position [m]")
    axes[0].legend(ncol=4, fontsize=8)
    axes[1].plot(m["t"], 1e3 * m["zmp_err_x"], label="x")
    axes[1].plot(m["t"], 1e3 * m["zmp_err_y"], label="y")
    axes[1].set_ylabel("ZMP error [mm]")
    axes[1].legend(fontsize=8)
    axes[2].plot(m["t"], 1e3 * m["zmp_margin"], label="margin to polygon edge")
    axes[2].set_ylabel("ZMP margin [mm]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    return _save(fig, path)


def zmp_error_figure(runs: list[tuple[str, pd.DataFrame]], axis: str, path: Path,
                     number: int) -> Path:
    """Fig. 8 (x) / Fig. 9 (y): ZMP error over time, one curve per run."""
    fig, ax = plt.subplots(figsize=(8, 4))
    for label, m in runs:
        ax.plot(m["t"], 1e3 * m[f"zmp_err_{axis}"], label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"ZMP error {axis} [mm]")
    ax.set_title(f"Fig. {number}: error of ZMP in {axis}-direction")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def tracking_figure(m: pd.DataFrame, prefix: str, path: Path, title: str, unit: str) -> Path:
    """Fig. 10 (dq) / Fig. 11 (dqd): tracking errors of the paper's joints 1–14."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    groups = (range(1, 7), range(7, 13), range(13, 19))
    names = ("support leg 1–6", "swing leg 7–12", "trunk 13–14, arms 15–18")
    for ax, idx, name in zip(axes, groups, names, strict=True):
        for i in idx:
            ax.plot(m["t"], m[f"{prefix}_{i}"], label=str(i), lw=1)
        ax.set_ylabel(f"{name} [{unit}]", fontsize=8)
        ax.legend(ncol=6, fontsize=7)
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    axes[-1].set_xlabel("t [s]")
    return _save(fig, path)


def run_figures(folder: Path) -> list[Path]:
    """All figures one run folder supports."""
    m = pd.read_csv(folder / "metrics.csv")
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    figs = folder / "figures"
    out = [
        joints_figure(m, figs / "joints.png"),
        sole_forces_figure(m, figs / "sole_forces.png", float(s["robot_mass_kg"])),
        zmp_figure(m, figs / "zmp.png"),
    ]
    walking = (m["phase"] != "stand").any()
    if walking:
        label = _label(folder)
        out.append(zmp_error_figure([(label, m)], "x", figs / "fig08_zmp_err_x.png", 8))
        out.append(zmp_error_figure([(label, m)], "y", figs / "fig09_zmp_err_y.png", 9))
        out.append(tracking_figure(m, "dq", figs / "fig10_dq.png",
                                   "Fig. 10: errors of tracking nominal angles", "rad"))
        out.append(tracking_figure(m, "dqd", figs / "fig11_dqd.png",
                                   "Fig. 11: errors of tracking nominal angular velocities",
                                   "rad/s"))
    if np.isfinite(m["R_hat"]).any():
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(m["t"], m["R_hat"])
        ax.set_xlabel("t [s]")
        ax.set_ylabel("R̂")
        ax.set_title("Fig. 12: internal reinforcement")
        ax.grid(alpha=0.3)
        out.append(_save(fig, figs / "fig12_internal_reinforcement.png"))
    return out


def sweep_figures(folder: Path, runs: list[Path]) -> list[Path]:
    """Overlays across the runs of a sweep."""
    data = [(f"{r.name}: {_label(r)}", pd.read_csv(r / "metrics.csv")) for r in runs]
    figs = folder / "figures"
    return [
        zmp_error_figure(data, "x", figs / "fig08_zmp_err_x.png", 8),
        zmp_error_figure(data, "y", figs / "fig09_zmp_err_y.png", 9),
    ]
