"""Figures of one run, and overlays across a sweep. Paper figures are named fig06…fig14."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.report.style import save_figure  # noqa: E402
from bipedrl.robot.joints import URDF_JOINTS, Side  # noqa: E402

LEG_KINDS = ("hip_roll", "hip_yaw", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def _label(folder: Path) -> str:
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    slope = f", γ=({s['slope_x_deg']:g}°, {s['slope_y_deg']:g}°)" if (
        s["slope_x_deg"] or s["slope_y_deg"]) else ""
    return f"{s['experiment']}, {s['controller']}{slope} (seed {s['seed']}, {s['status']})"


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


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
    return save_figure(fig, path)


def tracking_figure(m: pd.DataFrame, prefix: str, path: Path, title: str, unit: str) -> Path:
    """Fig. 10 (dq) / Fig. 11 (dqd): tracking errors of the paper's joints, numbered as the
    paper (from the support leg): (a) support leg 1–6, (b) swing leg 7–12, (c) trunk 13–14."""
    from bipedrl.report.gait_figures import PAPER_JOINT_LABELS

    fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=True)
    groups = (range(1, 7), range(7, 13), range(13, 15))
    names = ("a  support leg, joints 1–6", "b  swing leg, joints 7–12", "c  trunk, joints 13–14")
    for ax, idx, name in zip(axes, groups, names, strict=True):
        for i in idx:
            ax.plot(m["t"], m[f"{prefix}_{i}"], label=PAPER_JOINT_LABELS[i - 1], lw=1)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel(f"error [{unit}]")
        ax.legend(ncol=3, fontsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    axes[-1].set_xlabel("t [s]")
    return save_figure(fig, path)


def _corners(m: pd.DataFrame) -> np.ndarray:
    """(N, 2, 4, 2) sole corners [left, right] x corner 1..4 x (x, y), m."""
    cols = [f"corner_{ax}_{s}_{k}" for s in ("left", "right") for k in range(1, 5)
            for ax in ("x", "y")]
    return m[cols].to_numpy().reshape(-1, 2, 4, 2)


def topview_figure(m: pd.DataFrame, path: Path, z1_margin: float, title: str,
                   ref_label: str) -> Path:
    from bipedrl.report.gait_figures import zmp_topview

    return zmp_topview(m["t"].to_numpy(), m[["zmp_x", "zmp_y"]].to_numpy(), _corners(m),
                       m[["fz_left", "fz_right"]].to_numpy(), path, z1_margin, title,
                       zmp_ref=m[["zmp0_x", "zmp0_y"]].to_numpy(), ref_label=ref_label)


def _config(folder: Path) -> dict:
    from omegaconf import OmegaConf

    p = folder / ".hydra" / "config.yaml"
    return OmegaConf.to_container(OmegaConf.load(p)) if p.is_file() else {}  # type: ignore


def _z1(cfg: dict) -> float:
    return float(cfg.get("balance", {}).get("z1_margin", 0.025))


def nominal_figures(folder: Path, m: pd.DataFrame, cfg: dict) -> list[Path]:
    """Fig. 6, Fig. 7 and the ZMP top view of a nominal-gait folder (``nominal.npz``)."""
    from bipedrl.gait.nominal import link_positions
    from bipedrl.gait.record import load_gait, paper_sides
    from bipedrl.report.gait_figures import fig06_stick, fig07_nominal
    from bipedrl.robot.joints import to_paper
    from bipedrl.robot.params import RobotParams

    gait = load_gait(folder / "nominal.npz")
    figs = folder / "figures"
    walk = cfg.get("gait", {}).get("kind") == "walk"
    side: Side = "right" if str(paper_sides(gait.support)[0]) == "right" else "left"
    what = f"{'walk' if walk else 'half-step'}, numbering with the {side} leg as support leg"
    links = link_positions(RobotParams(), gait)
    out = [fig06_stick(links, gait.t, figs / "fig06_stick.png", figs / "fig06_stick.gif",
                       n_frames=11 if walk else 7, spread=0.0 if walk else 0.5,
                       by_distance=walk,
                       title=f"Fig. 6: nominal {'walk' if walk else 'half-step'} "
                             "(left limbs blue, right red)"),
           fig07_nominal(gait.t, to_paper(gait.q0, side), to_paper(gait.dq0, side),
                         figs / "fig07_nominal.png",
                         title=f"Fig. 7: nominal joint angles and velocities ({what})")]
    out.append(topview_figure(m, figs / "zmp_topview.png", _z1(cfg),
                              "Nominal gait: model ZMP of the nominal motion vs planned ZMP",
                              "planned ZMP p_ref"))
    return out


def real_stick_figure(folder: Path, label: str) -> Path | None:
    """Stick figure of the simulated motion from ``log.mcap`` /tf (side and front view)."""
    from bipedrl.report.gait_figures import fig06_stick, tf_links, with_extras
    from bipedrl.robot.params import RobotParams

    mcap = folder / "log.mcap"
    if not mcap.is_file():
        return None
    try:
        t, P, Q = tf_links(mcap)
    except FileNotFoundError:
        return None
    if len(t) < 2:
        return None
    links = with_extras(P, Q, RobotParams())
    return fig06_stick(links, t, folder / "figures" / "stick_real.png", n_frames=7, spread=0.5,
                       title=f"Simulated motion from /tf: {label}")


def run_figures(folder: Path) -> list[Path]:
    """All figures one run folder supports (see ``bipedrl.report``)."""
    m = pd.read_csv(folder / "metrics.csv")
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    cfg = _config(folder)
    figs = folder / "figures"
    out = [
        joints_figure(m, figs / "joints.png"),
        sole_forces_figure(m, figs / "sole_forces.png", float(s["robot_mass_kg"])),
        zmp_figure(m, figs / "zmp.png"),
    ]
    if (folder / "nominal.npz").is_file():
        return out + nominal_figures(folder, m, cfg)
    label = _label(folder)
    if (m["phase"] != "stand").any():
        out.append(zmp_error_figure([(label, m)], "x", figs / "fig08_zmp_err_x.png", 8))
        out.append(zmp_error_figure([(label, m)], "y", figs / "fig09_zmp_err_y.png", 9))
        out.append(tracking_figure(m, "dq", figs / "fig10_dq.png",
                                   f"Fig. 10: errors of tracking nominal angles, {label}",
                                   "rad"))
        out.append(tracking_figure(m, "dqd", figs / "fig11_dqd.png",
                                   "Fig. 11: errors of tracking nominal angular velocities, "
                                   f"{label}", "rad/s"))
        out.append(topview_figure(m, figs / "zmp_topview.png", _z1(cfg),
                                  f"ZMP path over the footprints, {label}",
                                  "nominal ZMP 0_zmp"))
        stick = real_stick_figure(folder, label)
        if stick is not None:
            out.append(stick)
    out += _learning(folder, m)
    return out


def _learning(folder: Path, m: pd.DataFrame) -> list[Path]:
    """Learning figures (``bipedrl.report.learning`` where a learner ran), else Fig. 12 from
    the per-step R̂ when it was recorded."""
    try:
        from bipedrl.report.learning import learning_figures
    except ImportError:
        learning_figures = None  # type: ignore[assignment]
    out = list(learning_figures(folder)) if learning_figures is not None else []
    if not any(p.name.startswith("fig12") for p in out) and np.isfinite(m["R_hat"]).any():
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(m["t"], m["R_hat"])
        ax.set_xlabel("t [s]")
        ax.set_ylabel("R̂ [-]")
        ax.set_title("Fig. 12: internal reinforcement")
        ax.grid(alpha=0.3)
        out.append(save_figure(fig, folder / "figures" / "fig12_internal_reinforcement.png"))
    return out


def sweep_label(run: Path) -> str:
    """``<experiment> <controller> γ=(x°, y°) seed s [status]`` of a run folder."""
    s = pd.read_csv(run / "summary.csv").iloc[0]
    slope = f"γ=({s['slope_x_deg']:g}°, {s['slope_y_deg']:g}°)"
    return f"{s['experiment']} {s['controller']} {slope} seed {s['seed']} [{s['status']}]"


def sweep_figures(folder: Path, runs: list[Path]) -> list[Path]:
    """Fig. 8 / Fig. 9 overlays of the ZMP error across the runs of a sweep."""
    data = [(sweep_label(r), pd.read_csv(r / "metrics.csv", usecols=["t", "zmp_err_x",
                                                                      "zmp_err_y"]))
            for r in runs]
    figs = folder / "figures"
    return [
        zmp_error_figure(data, "x", figs / "fig08_zmp_err_x.png", 8),
        zmp_error_figure(data, "y", figs / "fig09_zmp_err_y.png", 9),
    ]
