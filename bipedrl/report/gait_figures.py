"""Figures of the nominal gait: Fig. 6 (stick figure of the half-step) and Fig. 7
(nominal joint angles and velocities). Pure drawing: inputs are arrays, output files."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: Paper joint numbers 1–14 (Fig. 1): support leg 1–6, swing leg 7–12, trunk 13–14.
PAPER_JOINT_LABELS = (
    "1 ankle roll", "2 ankle pitch", "3 knee", "4 hip pitch", "5 hip yaw", "6 hip roll",
    "7 ankle roll", "8 ankle pitch", "9 knee", "10 hip pitch", "11 hip yaw", "12 hip roll",
    "13 waist pitch", "14 waist roll",
)


def _segments() -> list[tuple[str, str, str]]:
    """(from, to, colour) of the stick figure; names are ``link_positions`` keys."""
    segs = [("left_thigh", "right_thigh", "k"), ("pelvis", "waist_link", "k"),
            ("waist_link", "head", "k"), ("head", "head_top", "k"),
            ("left_upper_arm", "right_upper_arm", "k")]
    for side, c in (("left", "tab:blue"), ("right", "tab:red")):
        segs += [(f"{side}_thigh", f"{side}_shin", c), (f"{side}_shin", f"{side}_ankle", c),
                 (f"{side}_ankle", f"{side}_foot", c), (f"{side}_foot", f"{side}_heel", c),
                 (f"{side}_foot", f"{side}_toe", c), (f"{side}_heel", f"{side}_toe", c),
                 (f"{side}_upper_arm", f"{side}_forearm", c),
                 (f"{side}_forearm", f"{side}_hand", c)]
    segs.append(("pelvis", "left_thigh", "k"))
    segs.append(("pelvis", "right_thigh", "k"))
    return segs


def _draw(ax, links: dict[str, np.ndarray], k: int, axes: tuple[int, int],
          alpha: float = 1.0, lw: float = 1.5, dx: float = 0.0) -> list:
    artists = []
    for a, b, c in _segments():
        if a in links and b in links:
            p, q = links[a][k], links[b][k]
            (ln,) = ax.plot([p[axes[0]] + dx, q[axes[0]] + dx], [p[axes[1]], q[axes[1]]], color=c,
                            alpha=alpha, lw=lw, solid_capstyle="round")
            artists.append(ln)
    return artists


def fig06_stick(link_positions: dict[str, np.ndarray], t: np.ndarray, path: str | Path,
                gif_path: str | Path | None = None, n_frames: int = 7,
                spread: float = 0.5) -> Path:
    """Stick figure of the half-step at ``n_frames`` instants: side (x–z) and front (y–z)
    views, as Fig. 6. ``link_positions``: name -> (N, 3) world positions, m; ``t`` (N,) s.
    In the side view snapshot i is drawn ``i·spread`` m further right (legibility) on top
    of its real forward motion. Left limbs blue, right red. Writes ``path`` (PNG) and, if
    pillow is importable, an animated GIF at ``gif_path``."""
    path = Path(path)
    t = np.asarray(t)
    idx = np.linspace(0, len(t) - 1, n_frames).round().astype(int)
    fig, (ax_s, ax_f) = plt.subplots(1, 2, figsize=(13, 5),
                                     gridspec_kw={"width_ratios": [3.5, 1]})
    for i, k in enumerate(idx):
        alpha = 0.25 + 0.75 * i / max(1, n_frames - 1)
        _draw(ax_s, link_positions, k, (0, 2), alpha, dx=i * spread)
        _draw(ax_f, link_positions, k, (1, 2), alpha)
        x_label = link_positions["pelvis"][k, 0] + i * spread
        ax_s.text(x_label, -0.12, f"{t[k]:.3f} s", ha="center", fontsize=8)
    ax_s.set_ylim(-0.2, None)
    for ax, title, xl in ((ax_s, f"side view (snapshots spread by {spread} m)", "x [m]"),
                          (ax_f, "front view", "y [m]")):
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_aspect("equal")
        ax.set_title(title)
        ax.set_xlabel(xl)
        ax.set_ylabel("z [m]")
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 6: nominal half-step (left limbs blue, right red)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    if gif_path is not None:
        _gif(link_positions, t, Path(gif_path))
    return path


def _gif(links: dict[str, np.ndarray], t: np.ndarray, gif_path: Path, fps: int = 20) -> None:
    try:
        import PIL  # noqa: F401
        from matplotlib.animation import FuncAnimation, PillowWriter
    except ImportError:
        return
    step = max(1, int(round(1.0 / (fps * (t[1] - t[0])))))
    frames = list(range(0, len(t), step))
    allp = np.concatenate([v for v in links.values()], axis=0)
    fig, (ax_s, ax_f) = plt.subplots(1, 2, figsize=(8, 4),
                                     gridspec_kw={"width_ratios": [2.2, 1]})
    lims = ((allp[:, 0].min() - 0.1, allp[:, 0].max() + 0.1),
            (allp[:, 1].min() - 0.1, allp[:, 1].max() + 0.1))

    def update(k: int) -> list:
        out = []
        for ax, axes, xl in ((ax_s, (0, 2), lims[0]), (ax_f, (1, 2), lims[1])):
            ax.cla()
            ax.axhline(0.0, color="0.5", lw=0.8)
            ax.set_xlim(*xl)
            ax.set_ylim(-0.05, allp[:, 2].max() + 0.1)
            ax.set_aspect("equal")
            out += _draw(ax, links, k, axes)
        ax_s.set_title(f"t = {t[k]:.3f} s")
        return out

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    gif_path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(gif_path, writer=PillowWriter(fps=fps))
    plt.close(fig)


def fig07_nominal(t: np.ndarray, q_paper: np.ndarray, dq_paper: np.ndarray,
                  path: str | Path) -> Path:
    """Nominal joint angles (rad) and velocities (rad/s) in the paper's numbering, as Fig. 7:
    (a) support leg joints 1–6, (b) swing leg joints 7–12 and trunk joints 13–14.
    ``q_paper``, ``dq_paper``: (N, 18) in paper order (bipedrl.robot.joints.to_paper)."""
    path = Path(path)
    fig, axs = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    groups = (range(0, 6), range(6, 14))
    for col, (grp, title) in enumerate(zip(groups, ("a  support leg, joints 1–6",
                                                    "b  swing leg 7–12, trunk 13–14"),
                                           strict=True)):
        for i in grp:
            style = "--" if i >= 12 else "-"
            axs[0, col].plot(t, q_paper[:, i], style, label=PAPER_JOINT_LABELS[i])
            axs[1, col].plot(t, dq_paper[:, i], style, label=PAPER_JOINT_LABELS[i])
        axs[0, col].set_title(title)
        axs[0, col].set_ylabel("q0 [rad]")
        axs[1, col].set_ylabel("dq0 [rad/s]")
        axs[1, col].set_xlabel("t [s]")
        axs[0, col].legend(fontsize=7, ncol=2)
        for ax in axs[:, col]:
            ax.grid(alpha=0.3)
    fig.suptitle("Fig. 7: nominal joint angles and angular velocities of the half-step")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
