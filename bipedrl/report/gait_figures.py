"""Figures of the nominal gait: Fig. 6 (stick figure of the half-step) and Fig. 7
(nominal joint angles and velocities). Pure drawing: inputs are arrays, output files."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from bipedrl.report.style import save_figure  # noqa: E402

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
                spread: float = 0.5,
                title: str = "Fig. 6: nominal half-step (left limbs blue, right red)",
                by_distance: bool = False, normal: np.ndarray | None = None) -> Path:
    """Stick figure of the half-step at ``n_frames`` instants: side (x–z) and front (y–z)
    views, as Fig. 6. ``link_positions``: name -> (N, 3) world positions, m; ``t`` (N,) s.
    In the side view snapshot i is drawn ``i·spread`` m further right (legibility) on top
    of its real forward motion. Left limbs blue, right red. ``normal``: the ground plane's
    normal (world; the plane through the origin), drawn under each snapshot where it is not
    horizontal (default: the ground z = 0). Writes ``path`` (PNG) and, if pillow is
    importable, an animated GIF at ``gif_path``."""
    path = Path(path)
    t = np.asarray(t)
    idx = np.linspace(0, len(t) - 1, n_frames).round().astype(int)
    if by_distance:  # evenly spaced in pelvis travel (a walk stands still at its ends)
        x = link_positions["pelvis"][:, 0]
        travel = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(x)))])
        idx = np.searchsorted(travel, np.linspace(0.0, travel[-1], n_frames))
        idx = np.unique(np.clip(idx, 0, len(t) - 1))
        n_frames = len(idx)
    fig, (ax_s, ax_f) = plt.subplots(1, 2, figsize=(13, 5),
                                     gridspec_kw={"width_ratios": [3.5, 1]})
    n = None if normal is None else np.asarray(normal, float) / np.linalg.norm(normal)
    inclined = n is not None and abs(n[2]) < 1.0 - 1e-12

    def ground_z(x, y):  # the plane n·p = 0 at (x, y)
        return 0.0 if not inclined else -(n[0] * x + n[1] * y) / n[2]  # type: ignore[index]

    z_low = 0.0
    for i, k in enumerate(idx):
        alpha = 0.25 + 0.75 * i / max(1, n_frames - 1)
        _draw(ax_s, link_positions, k, (0, 2), alpha, dx=i * spread)
        _draw(ax_f, link_positions, k, (1, 2), alpha)
        px, py = link_positions["pelvis"][k, :2]
        z0 = ground_z(px, py)
        z_low = min(z_low, z0)
        if inclined:  # the ground under this snapshot, in both views
            xs, ys = px + np.array([-0.35, 0.35]), py + np.array([-0.3, 0.3])
            ax_s.plot(xs + i * spread, ground_z(xs, py), color="0.5", lw=0.8)
            ax_f.plot(ys, ground_z(px, ys), color="0.5", lw=0.8, alpha=alpha)
        ax_s.text(px + i * spread, z0 - 0.12, f"{t[k]:.3f} s", ha="center", fontsize=8)
    ax_s.set_ylim(z_low - 0.2, None)
    side = f"side view (snapshot i drawn i·{spread} m further right)" if spread else "side view"
    for ax, sub, xl in ((ax_s, side, "x [m]"), (ax_f, "front view", "y [m]")):
        if not inclined:
            ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_aspect("equal")
        ax.set_title(sub)
        ax.set_xlabel(xl)
        ax.set_ylabel("z [m]")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    save_figure(fig, path)
    if gif_path is not None:
        _gif(link_positions, t, Path(gif_path))
    return path


def _gif(links: dict[str, np.ndarray], t: np.ndarray, gif_path: Path, fps: int = 20,
         max_frames: int = 60) -> None:
    """Animated side + front view; at most ``max_frames`` frames (played in real time)."""
    try:
        import PIL  # noqa: F401
        from matplotlib.animation import FuncAnimation, PillowWriter
    except ImportError:
        return
    dt = float(t[1] - t[0])
    step = max(1, int(round(1.0 / (fps * dt))), int(np.ceil(len(t) / max_frames)))
    fps = max(1, int(round(1.0 / (step * dt))))
    frames = list(range(0, len(t), step))
    allp = np.concatenate([v for v in links.values()], axis=0)
    fig, (ax_s, ax_f) = plt.subplots(1, 2, figsize=(8, 4),
                                     gridspec_kw={"width_ratios": [2.2, 1]})
    lims = ((allp[:, 0].min() - 0.1, allp[:, 0].max() + 0.1),
            (allp[:, 1].min() - 0.1, allp[:, 1].max() + 0.1))
    segs = [(a, b, c) for a, b, c in _segments() if a in links and b in links]
    lines: list[tuple] = []
    for ax, axes, xl, xlabel in ((ax_s, (0, 2), lims[0], "x [m]"),
                                 (ax_f, (1, 2), lims[1], "y [m]")):
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_xlim(*xl)
        ax.set_ylim(-0.05, allp[:, 2].max() + 0.1)
        ax.set_aspect("equal")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("z [m]")
        for a, b, c in segs:
            (ln,) = ax.plot([], [], color=c, lw=1.5, solid_capstyle="round")
            lines.append((ln, a, b, axes))
    fig.tight_layout()

    def update(k: int) -> list:
        for ln, a, b, axes in lines:
            p, q = links[a][k], links[b][k]
            ln.set_data([p[axes[0]], q[axes[0]]], [p[axes[1]], q[axes[1]]])
        ax_s.set_title(f"t = {t[k]:.3f} s")
        return [ln for ln, *_ in lines]

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    gif_path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(gif_path, writer=PillowWriter(fps=fps), dpi=80)
    plt.close(fig)


def fig07_nominal(t: np.ndarray, q_paper: np.ndarray, dq_paper: np.ndarray,
                  path: str | Path,
                  title: str = "Fig. 7: nominal joint angles and angular velocities of the "
                               "half-step") -> Path:
    """Nominal joint angles (rad) and velocities (rad/s) in the paper's numbering, as Fig. 7:
    (a) support leg joints 1–6, (b) swing leg joints 7–12 and trunk joints 13–14.
    ``q_paper``, ``dq_paper``: (N, 18) in paper order (bipedrl.robot.joints.to_paper)."""
    path = Path(path)
    fig, axs = plt.subplots(2, 2, figsize=(12, 7.8), sharex=True)
    groups = (range(0, 6), range(6, 14))
    subs = ("a  support leg, joints 1–6", "b  swing leg 7–12, trunk 13–14 (dashed; dotted: ≡ 0)")
    for col, (grp, sub) in enumerate(zip(groups, subs, strict=True)):
        for i in grp:
            style = "--" if i >= 12 else "-"
            label = PAPER_JOINT_LABELS[i]
            if not (np.any(q_paper[:, i]) or np.any(dq_paper[:, i])):
                label += " (≡ 0)"  # drawn, but hidden under the zero line: say so
                style = ":"
            axs[0, col].plot(t, q_paper[:, i], style, label=label)
            axs[1, col].plot(t, dq_paper[:, i], style, label=label)
        axs[0, col].set_title(sub)
        axs[0, col].set_ylabel("q0 [rad]")
        axs[1, col].set_ylabel("q̇0 [rad/s]")  # not dq: dq_<i> in metrics.csv is q − q0
        axs[1, col].set_xlabel("t [s]")
        axs[1, col].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16),
                           ncol=3)  # below the data, not over the knee curve
        for ax in axs[:, col]:
            ax.grid(alpha=0.3)
    fig.suptitle(title)
    save_figure(fig, path)  # tight: the legends below the axes are kept
    return path


# ---------------------------------------------------------------- recorded motion (/tf)
def tf_links(mcap_path: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray],
                                               dict[str, np.ndarray]]:
    """Times (N,) s, positions name -> (N, 3) m and quaternions name -> (N, 4) x, y, z, w of
    every ``/tf`` frame of a run's ``log.mcap`` (world frame). The last file's frames are
    kept (the report's stick figure and its animation read the same file: decoded once)."""
    st = os.stat(mcap_path)
    key = (str(Path(mcap_path).resolve()), st.st_mtime_ns, st.st_size)
    if _TF_CACHE.get("key") != key:
        _TF_CACHE.clear()
        _TF_CACHE.update(key=key, value=_read_tf(mcap_path))
    t, P, Q = _TF_CACHE["value"]
    return t.copy(), {n: v.copy() for n, v in P.items()}, {n: v.copy() for n, v in Q.items()}


_TF_CACHE: dict = {}


def _read_tf(mcap_path: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray],
                                             dict[str, np.ndarray]]:
    from bipedrl.recording.reader import read_topic

    df = read_topic(mcap_path, "/tf")
    if df.empty:
        raise FileNotFoundError(f"{mcap_path}: no /tf messages")
    t = np.array([m[0]["timestamp"]["sec"] + 1e-9 * m[0]["timestamp"]["nsec"]
                  for m in df["transforms"]])
    names = [tr["child_frame_id"] for tr in df["transforms"].iloc[0]]
    P = {n: np.zeros((len(t), 3)) for n in names}
    Q = {n: np.zeros((len(t), 4)) for n in names}
    for k, msg in enumerate(df["transforms"]):
        for tr in msg:
            a, r = tr["translation"], tr["rotation"]
            P[tr["child_frame_id"]][k] = (a["x"], a["y"], a["z"])
            Q[tr["child_frame_id"]][k] = (r["x"], r["y"], r["z"], r["w"])
    return t, P, Q


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, 3) vector v (3,) rotated by quaternions q (N, 4) x, y, z, w."""
    u, w = q[:, :3], q[:, 3:4]
    c = np.cross(u, v)
    return v + 2.0 * (w * c + np.cross(u, c))


def with_extras(P: dict[str, np.ndarray], Q: dict[str, np.ndarray],
                params) -> dict[str, np.ndarray]:
    """``P`` plus the points :func:`bipedrl.gait.nominal.link_positions` adds for the stick
    figure (heel, toe, hand, head top), from the link frames' orientations."""
    from bipedrl.gait.nominal import stick_points

    extra = stick_points(params)
    out = dict(P)
    for name, (parent, p) in extra.items():
        if parent in P:
            out[name] = P[parent] + _rotate(Q[parent], np.array(p, float))
    return out


# ---------------------------------------------------------------- ZMP top view
def inset_polygon(poly: np.ndarray, margin: float) -> np.ndarray:
    """Convex CCW polygon (m, 2) shrunk inwards by ``margin`` m (edges moved in, adjacent
    lines intersected); empty (0, 2) when nothing is left."""
    m = len(poly)
    if m < 3:
        return np.zeros((0, 2))
    e = np.roll(poly, -1, axis=0) - poly
    n = np.stack([-e[:, 1], e[:, 0]], axis=1) / np.hypot(e[:, 0], e[:, 1])[:, None]  # inward
    p = poly + margin * n  # a point on each moved edge line
    out = []
    for i in range(m):
        j = (i - 1) % m  # previous edge
        A = np.array([e[j], -e[i]]).T
        if abs(np.linalg.det(A)) < 1e-12:
            continue
        s = np.linalg.solve(A, p[i] - p[j])
        out.append(p[j] + s[0] * e[j])
    out_a = np.array(out)
    if len(out_a) < 3:
        return np.zeros((0, 2))
    # a margin larger than the polygon turns it inside out: the orientation flips
    area = 0.5 * np.sum(out_a[:, 0] * np.roll(out_a[:, 1], -1)
                        - np.roll(out_a[:, 0], -1) * out_a[:, 1])
    return out_a if area > 0 else np.zeros((0, 2))


def _support_phases(on: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of the runs of constant contact state ``on`` (N, 2) bool."""
    code = on[:, 0].astype(int) + 2 * on[:, 1].astype(int)
    cuts = np.flatnonzero(np.diff(code)) + 1
    edges = np.concatenate([[0], cuts, [len(code)]])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)
            if code[a] > 0]


def zmp_topview(t: np.ndarray, zmp: np.ndarray, corners: np.ndarray, fz: np.ndarray,
                path: str | Path, z1_margin: float, title: str,
                zmp_ref: np.ndarray | None = None, ref_label: str = "nominal ZMP",
                min_phase_s: float = 0.02) -> Path:
    """Top view (x–y) of the ZMP path over the footprints.

    ``zmp`` (N, 2) m, ``corners`` (N, 2, 4, 2) sole corners of [left, right], ``fz`` (N, 2) N
    sole-normal forces (a foot with more than 1 N is in contact), ``zmp_ref`` (N, 2) drawn
    dashed. Each run of constant contact lasting ``min_phase_s`` or more gets its footprints
    (solid: left blue, right red) and its safety zone Z1 (support polygon shrunk by
    ``z1_margin``, green dotted), drawn at the middle of the run.
    """
    from bipedrl.balance.polygon import convex_hull

    path = Path(path)
    on = fz > 1.0
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    pts = np.concatenate([corners.reshape(-1, 2), zmp[np.isfinite(zmp).all(axis=1)]])
    span = np.ptp(pts, axis=0) + 0.05  # (2,) m
    wide = span[0] > 3.0 * span[1]
    fig, ax = plt.subplots(figsize=(14, 4.5) if wide else (11, 6))
    drawn: list[np.ndarray] = []
    z1_label = f"safety zone Z1 ({1e3 * z1_margin:.0f} mm inside the polygon)"
    for a, b in _support_phases(on):
        if (b - a) * dt < min_phase_s:
            continue
        k = (a + b) // 2
        for f, c in ((0, "tab:blue"), (1, "tab:red")):
            if not on[k, f]:
                continue
            rect = corners[k, f][[0, 1, 3, 2]]  # F1, F2, F4, F3 around the sole
            if any(np.abs(rect - d).max() < 0.005 for d in drawn):
                continue
            drawn.append(rect)
            ax.fill(rect[:, 0], rect[:, 1], color=c, alpha=0.12)
            ax.plot(*np.vstack([rect, rect[:1]]).T, color=c, lw=1.2)
        hull = convex_hull(corners[k][on[k]].reshape(-1, 2))
        z1 = inset_polygon(hull, z1_margin)
        if len(z1):
            ax.plot(*np.vstack([z1, z1[:1]]).T, ":", color="tab:green", lw=1.2,
                    label=z1_label)
            z1_label = "_nolegend_"
    if zmp_ref is not None:
        ax.plot(zmp_ref[:, 0], zmp_ref[:, 1], "k--", lw=1.2, label=ref_label)
    sc = ax.scatter(zmp[:, 0], zmp[:, 1], c=t, s=3, cmap="viridis", label="ZMP (colour = t)")
    fig.colorbar(sc, ax=ax, label="t [s]", orientation="horizontal" if wide else "vertical",
                 fraction=0.05, pad=0.12 if wide else 0.02, aspect=40 if wide else 20)
    ax.plot([], [], color="tab:blue", label="left footprint")
    ax.plot([], [], color="tab:red", label="right footprint")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if wide:
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    else:
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.17), ncol=3)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
