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


TOUCHDOWN_N = 50.0
"""Sole-normal force at which a landing foot counts as touched down, N (the support
detector's ``on`` threshold)."""


def first_touchdown(m: pd.DataFrame) -> tuple[str, float] | None:
    """(foot, time) of the first foot that lands (its fz rises through TOUCHDOWN_N after being
    off the ground), or None."""
    best: tuple[str, float] | None = None
    for foot in ("left", "right"):
        fz = m[f"fz_{foot}"].to_numpy()
        off = np.flatnonzero(fz < 20.0)
        if off.size == 0:
            continue
        up = np.flatnonzero((fz[1:] >= TOUCHDOWN_N) & (fz[:-1] < TOUCHDOWN_N)) + 1
        up = up[up > off[0]]
        if up.size and (best is None or m["t"].iloc[up[0]] < best[1]):
            best = (foot, float(m["t"].iloc[up[0]]))
    return best


def impact_figures(runs: list[tuple[str, pd.DataFrame]], figs: Path,
                   before: float = 0.05, after: float = 0.2) -> list[Path]:
    """Fig. 13: vertical force of the landing foot around its touch-down; Fig. 14: ZMP error
    around it (|ZMP − 0_zmp| and its x, y); one curve per run, time from the touch-down."""
    events: list[tuple[str, pd.DataFrame, tuple[str, float]]] = []
    for label, m in runs:
        e = first_touchdown(m)
        if e is not None:
            events.append((label, m, e))
    if not events:
        return []
    f13, ax = plt.subplots(figsize=(8, 4))
    f14, axs = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for label, m, (foot, t0) in events:
        w = m[(m["t"] >= t0 - before) & (m["t"] <= t0 + after)]
        tt = 1e3 * (w["t"] - t0)
        ax.plot(tt, w[f"fz_{foot}"], label=f"{label} ({foot} foot)")
        axs[0].plot(tt, 1e3 * np.hypot(w["zmp_err_x"], w["zmp_err_y"]), label=label)
        axs[1].plot(tt, 1e3 * w["zmp_err_x"], label=f"{label} x")
        axs[1].plot(tt, 1e3 * w["zmp_err_y"], "--", label=f"{label} y")
    ax.set_xlabel("t − touch-down [ms]")
    ax.set_ylabel("landing foot F_z [N]")
    ax.set_title("Fig. 13: vertical ground reaction of the landing foot at heel strike")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    axs[0].set_ylabel("|ZMP error| [mm]")
    axs[0].set_title("Fig. 14: ZMP deviation after the landing foot strikes the ground")
    axs[1].set_ylabel("ZMP error [mm]")
    axs[1].set_xlabel("t − touch-down [ms]")
    for a in axs:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    return [save_figure(f13, figs / "fig13_impact_force.png"),
            save_figure(f14, figs / "fig14_impact_zmp.png")]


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
        if "dqref_1" in m and m["dqref_1"].notna().any():  # q_ref ran: its modification of q0
            out.append(tracking_figure(m, "dqref", figs / "qref_modification.png",
                                       f"q_ref − q0: modification by q_ref (Sect. 4.4), {label}",
                                       "rad"))
        out += impact_figures([(label, m)], figs)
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
    """Fig. 8 / Fig. 9 overlays of the ZMP error across the runs of a sweep, and Fig. 13 / 14
    (the landing foot's force and the ZMP error around its touch-down) where a foot lands."""
    cols = ["t", "zmp_err_x", "zmp_err_y", "fz_left", "fz_right"]
    data = [(sweep_label(r), pd.read_csv(r / "metrics.csv", usecols=cols)) for r in runs]
    figs = folder / "figures"
    return [
        zmp_error_figure(data, "x", figs / "fig08_zmp_err_x.png", 8),
        zmp_error_figure(data, "y", figs / "fig09_zmp_err_y.png", 9),
        *impact_figures(data, figs),
    ]
