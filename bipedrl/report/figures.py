"""Figures of one run, and overlays across a sweep. Paper figures are named fig06…fig14."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.report.impact import RunCurves, impact_figures  # noqa: E402
from bipedrl.report.style import (  # noqa: E402
    controller_colour,
    legend_outside,
    nested_width,
    save_figure,
)
from bipedrl.robot.joints import URDF_JOINTS, Side  # noqa: E402

LEG_KINDS = ("hip_roll", "hip_yaw", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")


def _label(folder: Path) -> str:
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    slope = f", γ=({s['slope_x_deg']:g}°, {s['slope_y_deg']:g}°)" if (
        s["slope_x_deg"] or s["slope_y_deg"]) else ""
    return f"{s['experiment']}, {s['controller']}{slope} (seed {s['seed']}, {s['status']})"


def joints_figure(m: pd.DataFrame, path: Path, label: str = "") -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    fig.suptitle(f"Joint angles (URDF names): {label}" if label else "Joint angles")
    for ax, side in zip(axes[:2], ("left", "right"), strict=True):
        for kind in LEG_KINDS:
            ax.plot(m["t"], m[f"q_{side}_{kind}"], label=kind)
        ax.set_ylabel(f"{side} leg q [rad]")
        legend_outside(ax, fontsize=7)
        ax.grid(alpha=0.3)
    for name in URDF_JOINTS[12:]:
        axes[2].plot(m["t"], m[f"q_{name}"], label=name)
    axes[2].set_ylabel("trunk, arms q [rad]")
    legend_outside(axes[2], fontsize=7)
    axes[2].grid(alpha=0.3)
    axes[2].set_xlabel("t [s]")
    return save_figure(fig, path)


def sole_forces_figure(m: pd.DataFrame, path: Path, mass: float | None = None,
                       label: str = "") -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    fig.suptitle(f"Sole sensors F1..F4 and normal forces: {label}" if label
                 else "Sole sensors F1..F4 and normal forces")
    for ax, side in zip(axes[:2], ("left", "right"), strict=True):
        for k in range(1, 5):
            ax.plot(m["t"], m[f"F{k}_{side}"], label=f"F{k}")
        ax.set_ylabel(f"{side} sole [N]")
        legend_outside(ax)
        ax.grid(alpha=0.3)
    axes[2].plot(m["t"], m["fz_left"], label="left")
    axes[2].plot(m["t"], m["fz_right"], label="right")
    axes[2].plot(m["t"], m["fz_left"] + m["fz_right"], "k", label="sum")
    if mass:
        axes[2].axhline(mass * 9.81, color="r", ls="--", lw=0.8, label="m·g")
    axes[2].set_ylabel("normal force [N]")
    axes[2].set_xlabel("t [s]")
    legend_outside(axes[2])
    axes[2].grid(alpha=0.3)
    return save_figure(fig, path)


def zmp_figure(m: pd.DataFrame, path: Path, label: str = "") -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    fig.suptitle(f"ZMP and COM: {label}" if label else "ZMP and COM")
    axes[0].plot(m["t"], m["zmp_x"], label="ZMP x")
    axes[0].plot(m["t"], m["com_x"], "--", label="COM x")
    axes[0].plot(m["t"], m["zmp_y"], label="ZMP y")
    axes[0].plot(m["t"], m["com_y"], "--", label="COM y")
    axes[0].set_ylabel("position [m]")
    legend_outside(axes[0])
    axes[1].plot(m["t"], 1e3 * m["zmp_err_x"], label="x")
    axes[1].plot(m["t"], 1e3 * m["zmp_err_y"], label="y")
    axes[1].set_ylabel("ZMP error [mm]")
    legend_outside(axes[1])
    axes[2].plot(m["t"], 1e3 * m["zmp_margin"], label="margin to polygon edge")
    axes[2].set_ylabel("ZMP margin [mm]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    return save_figure(fig, path)


def zmp_error_figure(runs: list[RunCurves], axis: str, path: Path, number: int) -> Path:
    """Fig. 8 (x) / Fig. 9 (y): ZMP error over time, one curve per run (colour = controller),
    with the bounds at which the ZMP leaves the safety zone Z1 (dotted), the measured
    touch-downs (vertical lines in the run's colour) and the nominal ones (black dashed). One
    run: its measured support shaded; a sweep: the nominal phase shaded (common to all)."""
    from bipedrl.report.phases import mark_touchdowns, shade_support, z1_error_bounds

    fig, ax = plt.subplots(figsize=(10, 4.2))
    single = len(runs) == 1
    shade_support(ax, runs[0].m, measured=single)
    for i, r in enumerate(runs):
        c = controller_colour(r.controller)
        t = r.m["t"].to_numpy()
        ax.plot(t, 1e3 * r.m[f"zmp_err_{axis}"], color=c, lw=nested_width(i, len(runs)),
                label=r.label)
        b = 1e3 * z1_error_bounds(r.m, r.z1_margin, axis)
        z1 = f"Z1 bound ({1e3 * r.z1_margin:.0f} mm inside the polygon)"
        ax.plot(t, b[:, 0], ":", color=c if not single else "tab:green", lw=1.1,
                label=z1 if i == 0 else "_nolegend_")
        ax.plot(t, b[:, 1], ":", color=c if not single else "tab:green", lw=1.1)
        mark_touchdowns(ax, r.m, colour=c if not single else "k",
                        label=None if i else ("measured touch-down" if single else
                                              "measured touch-down (in its run's colour)"),
                        nominal=i == 0)
    lim = np.nanpercentile(np.abs(np.concatenate(
        [1e3 * r.m[f"zmp_err_{axis}"].to_numpy() for r in runs])), 99.5)
    if np.isfinite(lim) and lim > 0:
        ax.set_ylim(-1.3 * lim, 1.3 * lim)  # bounds far off the data do not squash it
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"ZMP error {axis} [mm]")
    what = "measured support shaded" if single else "nominal double support shaded"
    ax.set_title(f"Fig. {number}: error of ZMP in {axis}-direction ({what})"
                 + (f"\n{runs[0].label}" if single else ""))
    ax.grid(alpha=0.3)
    legend_outside(ax)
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
        legend_outside(ax, fontsize=7)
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

    from bipedrl.report import saved

    p = folder / ".hydra" / "config.yaml"
    return OmegaConf.to_container(saved.config(folder)) if p.is_file() else {}  # type: ignore


def _z1(cfg: dict) -> float:
    return float(cfg.get("balance", {}).get("z1_margin", 0.025))


def nominal_figures(folder: Path, m: pd.DataFrame, cfg: dict) -> list[Path]:
    """Fig. 6, Fig. 7 and the ZMP top view of a nominal-gait folder (``nominal.npz``)."""
    from bipedrl.gait.nominal import link_positions
    from bipedrl.recording.gaitfile import load_gait
    from bipedrl.report.gait_figures import fig06_stick, fig07_nominal
    from bipedrl.robot.joints import paper_sides, to_paper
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


def real_stick_figure(folder: Path, label: str, cfg: dict | None = None) -> Path | None:
    """Stick figure of the simulated motion from ``log.mcap`` /tf (side and front view) on the
    run's ground (``cfg``: the run's saved config, read from ``folder`` if None)."""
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
    from bipedrl.robot.frames import ground_rotation

    links = with_extras(P, Q, RobotParams())
    terrain = (_config(folder) if cfg is None else cfg).get("terrain", {})
    normal = ground_rotation(float(terrain.get("slope_x_deg", 0.0)),
                             float(terrain.get("slope_y_deg", 0.0)))[:, 2]
    return fig06_stick(links, t, folder / "figures" / "stick_real.png", n_frames=7, spread=0.5,
                       title=f"Simulated motion from /tf: {label}", normal=normal)


def _curves(folder: Path, m: pd.DataFrame, label: str) -> RunCurves:
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    return RunCurves(label, str(s["controller"]), m, _z1(_config(folder)))


def run_figures(folder: Path) -> list[Path]:
    """All figures one run folder supports (see ``bipedrl.report``)."""
    m = pd.read_csv(folder / "metrics.csv")
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    cfg = _config(folder)
    figs = folder / "figures"
    label = _label(folder)
    bar = _progress(label)
    try:
        return _run_figures(folder, m, s, cfg, figs, label, bar)
    finally:
        bar.close()


def _progress(label: str):
    """A count of the figures drawn, on a terminal (tqdm; the GIF has its own bar)."""
    from bipedrl.progress import bar

    return bar(desc=f"report {label}", unit="figure")


def _run_figures(folder: Path, m: pd.DataFrame, s: pd.Series, cfg: dict, figs: Path,
                 label: str, bar) -> list[Path]:
    out = [
        joints_figure(m, figs / "joints.png", label),
        sole_forces_figure(m, figs / "sole_forces.png", float(s["robot_mass_kg"]), label),
        zmp_figure(m, figs / "zmp.png", label),
    ]
    bar.update(len(out))
    if (folder / "nominal.npz").is_file():
        return out + nominal_figures(folder, m, cfg)
    if (m["phase"] != "stand").any():
        run = [_curves(folder, m, label)]
        out.append(zmp_error_figure(run, "x", figs / "fig08_zmp_err_x.png", 8))
        out.append(zmp_error_figure(run, "y", figs / "fig09_zmp_err_y.png", 9))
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
        out += impact_figures(run, figs)
        out.append(topview_figure(m, figs / "zmp_topview.png", _z1(cfg),
                                  f"ZMP path over the footprints, {label}",
                                  "nominal ZMP 0_zmp"))
        stick = real_stick_figure(folder, label, cfg)
        if stick is not None:
            out.append(stick)
        bar.update(len(out) - bar.n)
    out += _learning(folder, m)
    bar.update(len(out) - bar.n)
    out += _animation(folder, m, cfg, label)
    bar.update(len(out) - bar.n)
    return out


def _animation(folder: Path, m: pd.DataFrame, cfg: dict, label: str) -> list[Path]:
    """``animation.gif`` and a PNG frame at each measured touch-down (``bipedrl.report.animation``),
    where the run has /tf in its log.mcap."""
    from bipedrl.report.animation import run_animation

    return run_animation(folder, m, cfg, label)


def _learning(folder: Path, m: pd.DataFrame) -> list[Path]:
    """Learning figures (``bipedrl.report.learning`` where a learner ran over episodes), else
    Fig. 12 from the per-step R̂ where a learner ran (R̂ is empty without one, and on the steps
    where P2 paused)."""
    from bipedrl.report.learning import learning_figures

    out = list(learning_figures(folder))
    r_hat = m["R_hat"].to_numpy()
    if not any(p.name.startswith("fig12") for p in out) and np.isfinite(r_hat).any():
        from bipedrl.report.phases import mark_touchdowns

        s = pd.read_csv(folder / "summary.csv").iloc[0]
        eps = sorted(m["episode"].dropna().unique()) if "episode" in m else [0]
        shown = [eps[0]] if len(eps) == 1 else [eps[0], eps[-1]]
        fig, ax = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
        colours = [controller_colour(str(s["controller"]))] if len(shown) == 1 else ["C0", "C3"]
        for e, c in zip(shown, colours, strict=True):
            me = m[m["episode"] == e] if "episode" in m else m
            name = "" if len(shown) == 1 else (" first episode" if e == eps[0] else
                                               f" last episode ({int(e)})")
            ax[0].plot(me["t"], me["R_hat"], color=c, lw=1, label="R̂" + name)
            ax[1].plot(me["t"], me["sigma"], color=c, lw=1, label="σ" + name)
        last = m[m["episode"] == shown[-1]] if "episode" in m else m
        if (last["phase"].astype(str) != "stand").any():  # the steps of the walk
            mark_touchdowns(ax[0], last, colour="0.5", label="measured touch-down",
                            nominal=False)
        paused = ~np.isfinite(last["R_hat"].to_numpy())
        if paused.any():
            ax[0].fill_between(last["t"], 0, 1, where=paused, color="0.85", lw=0,
                               transform=ax[0].get_xaxis_transform(),
                               label="P2 paused (R̂ empty)")
        ok = np.isfinite(r_hat)
        if np.all(r_hat[ok] == 0.0):
            v = m["v"].to_numpy()[ok]
            why = (" and v = 0 (the critic starts at 0): no tick saw a penalty R̄ > 0"
                   if np.all(v == 0.0) else "")
            ax[0].text(0.02, 0.9, f"R̂ = 0 at every step the learner ran{why}",
                       transform=ax[0].transAxes, fontsize=8)
        ax[0].set_ylabel("R̂ [-]")
        ax[1].set_ylabel("SAM σ [N·m]")
        ax[1].set_xlabel("t [s] (from the start of each episode)")
        ax[0].set_title(f"Fig. 12: internal reinforcement, {_label(folder)}")
        for a_ in ax:
            a_.grid(alpha=0.3)
            legend_outside(a_)
        out.append(save_figure(fig, folder / "figures" / "fig12_internal_reinforcement.png"))
    return out


def sweep_label(run: Path, varying: set[str] | None = None) -> str:
    """The controller of a run folder, then whatever else varies across the sweep (``varying``:
    experiment, slope, seed; all when None), and the status."""
    s = pd.read_csv(run / "summary.csv").iloc[0]
    varying = {"experiment", "slope", "seed"} if varying is None else varying
    parts = [str(s["controller"])]
    if "experiment" in varying:
        parts.insert(0, str(s["experiment"]))
    if "slope" in varying:
        parts.append(f"γ=({s['slope_x_deg']:g}°, {s['slope_y_deg']:g}°)")
    if "seed" in varying:
        parts.append(f"seed {s['seed']}")
    return " ".join(parts) + f" [{s['status']}]"


def sweep_figures(folder: Path, runs: list[Path]) -> list[Path]:
    """Fig. 8 / Fig. 9 overlays of the ZMP error across the runs of a sweep, and Fig. 13 / 14
    (forces, ZMP error and torques around the measured touch-down) where a foot lands."""
    S = pd.concat([pd.read_csv(r / "summary.csv") for r in runs], ignore_index=True)
    varying = {k for k, cols in (("experiment", ["experiment"]),
                                 ("slope", ["slope_x_deg", "slope_y_deg"]), ("seed", ["seed"]))
               if len(S[cols].drop_duplicates()) > 1}
    data = [_curves(r, pd.read_csv(r / "metrics.csv"), sweep_label(r, varying)) for r in runs]
    figs = folder / "figures"
    return [zmp_error_figure(data, "x", figs / "fig08_zmp_err_x.png", 8),
            zmp_error_figure(data, "y", figs / "fig09_zmp_err_y.png", 9),
            *impact_figures(data, figs)]
