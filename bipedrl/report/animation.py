"""A run you can watch: the stick figure from the recorded pose (``/tf`` of ``log.mcap``) with
the ZMP, the support polygon, the safety zone Z1 and the ground, as in Fig. 6.

``bipedrl report`` writes ``figures/animation.gif`` (blitted frames saved by Pillow, real time
at :data:`FPS` frames per second) and, at every measured touch-down of
:mod:`bipedrl.recording.steps`, the frame of the first /tf sample at or after it (/tf is
recorded every ``recording.tf_period``, 10 ms) as ``figures/anim_touchdown_<k>.png``.
Three views: side (x–z), front (y–z), top (x–y). Left limbs blue, right red; the ZMP a black
dot (on the ground in the side and front views), the nominal ZMP 0_zmp a black cross, the
support polygon of the feet in contact (more than 1 N) grey, Z1 green dotted. The ground is
the plane through the world origin with the normal of ``terrain`` (γ1, γ2) in the run's
config. Reads only the run folder.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from bipedrl.balance.polygon import (
    CONTACT_MIN_N,  # noqa: E402
    convex_hull,  # noqa: E402
)
from bipedrl.interrupts import check as check_interrupt

FPS = 20
"""Frames per second of the GIF (played in real time: one frame per 1/FPS s of the run)."""
MAX_FRAMES = 400
"""At most this many GIF frames (longer runs are played faster, said in the title)."""
GIF_DPI = 70
"""Resolution of the GIF: 13 × 5.6 in at 70 dpi, 910 × 392 pixels."""
TOUCHDOWN_DPI = 90
"""Resolution of the touch-down frames (PNG)."""


def ground_normal(slope_x_deg: float, slope_y_deg: float) -> np.ndarray:
    """(3,) world normal of the ground of a run (the plant's ``R_gw`` z axis)."""
    from bipedrl.robot.frames import ground_rotation  # pure; the one definition

    return ground_rotation(slope_x_deg, slope_y_deg)[:, 2]


def _ground_z(n: np.ndarray, x, y):
    """Height of the ground plane through the origin with normal ``n`` at (x, y), m."""
    return -(n[0] * np.asarray(x) + n[1] * np.asarray(y)) / n[2]


def _polygons(row: pd.Series, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(support polygon (m, 2), Z1 (k, 2)) of one metrics row; empty arrays without contact."""
    from bipedrl.report.gait_figures import inset_polygon

    pts = []
    for side in ("left", "right"):
        if float(row[f"fz_{side}"]) > CONTACT_MIN_N:
            pts += [(row[f"corner_x_{side}_{k}"], row[f"corner_y_{side}_{k}"])
                    for k in range(1, 5)]
    pts_a = np.array(pts, float).reshape(-1, 2)
    if len(pts_a) < 3 or not np.isfinite(pts_a).all():
        return np.zeros((0, 2)), np.zeros((0, 2))
    hull = convex_hull(pts_a)
    return hull, inset_polygon(hull, margin)


class StickScene:
    """The three views and their artists; :meth:`draw` moves them to one /tf sample."""

    def __init__(self, links: dict[str, np.ndarray], t: np.ndarray, m: pd.DataFrame,
                 normal: np.ndarray, z1_margin: float, title: str):
        from bipedrl.report.gait_figures import _segments

        self.links, self.t, self.m, self.n = links, t, m, normal
        self.z1_margin, self.title = z1_margin, title
        self.rows = np.clip(np.searchsorted(m["t"].to_numpy(), t - 1e-9), 0, len(m) - 1)
        allp = np.concatenate([v[np.isfinite(v).all(axis=1)] for v in links.values()], axis=0)
        lo, hi = allp.min(axis=0) - 0.15, allp.max(axis=0) + 0.15
        self.fig = fig = plt.figure(figsize=(13, 5.6))
        gs = fig.add_gridspec(1, 3, width_ratios=[2.2, 1, 1.8])
        self.ax_s = fig.add_subplot(gs[0, 0])
        self.ax_f = fig.add_subplot(gs[0, 1])
        self.ax_t = fig.add_subplot(gs[0, 2])
        zlo = min(float(_ground_z(normal, [lo[0], hi[0]], 0.0).min()), 0.0) - 0.05
        xs = np.array([lo[0], hi[0]])
        ys = np.array([lo[1], hi[1]])
        self.ground_s, = self.ax_s.plot(xs, _ground_z(normal, xs, 0.0), color="0.4", lw=1.5)
        self.ground_f, = self.ax_f.plot(ys, _ground_z(normal, 0.0, ys), color="0.4", lw=1.5)
        self.xs, self.ys = xs, ys
        for ax, (a, b), xl in ((self.ax_s, (0, 2), "x [m]"), (self.ax_f, (1, 2), "y [m]"),
                               (self.ax_t, (0, 1), "x [m]")):
            ax.set_xlim(lo[a], hi[a])
            ax.set_ylim(zlo if b == 2 else lo[b], hi[b])
            ax.set_aspect("equal")
            ax.set_xlabel(xl)
            ax.set_ylabel("z [m]" if b == 2 else "y [m]")
            ax.grid(alpha=0.3)
        self.ax_s.set_title("side view")
        self.ax_f.set_title("front view")
        self.ax_t.set_title("top view: ZMP, support polygon, Z1")
        segs = [(p, q, c) for p, q, c in _segments() if p in links and q in links]
        self.lines: list[tuple] = []  # (Line2D, from link, to link, (horizontal, vertical) axis)
        for ax, axes in ((self.ax_s, (0, 2)), (self.ax_f, (1, 2))):
            for p, q, c in segs:
                (ln,) = ax.plot([], [], color=c, lw=1.8, solid_capstyle="round")
                self.lines.append((ln, p, q, axes))
        self.poly_s, = self.ax_s.plot([], [], color="0.3", lw=5, alpha=0.5,
                                      solid_capstyle="butt")
        self.poly_f, = self.ax_f.plot([], [], color="0.3", lw=5, alpha=0.5,
                                      solid_capstyle="butt")
        self.zmp_s, = self.ax_s.plot([], [], "o", color="k", ms=5)
        self.zmp_f, = self.ax_f.plot([], [], "o", color="k", ms=5)
        self.poly_t = self.ax_t.fill([], [], color="0.6", alpha=0.35, lw=0,
                                     label="support polygon")[0]
        self.z1_t, = self.ax_t.plot([], [], ":", color="tab:green", lw=1.4,
                                    label=f"Z1 ({1e3 * z1_margin:.0f} mm inside)")
        self.feet_t = [self.ax_t.plot([], [], color=c, lw=1.0)[0]
                       for c in ("tab:blue", "tab:red")]
        self.trail_t, = self.ax_t.plot([], [], color="k", lw=0.6, alpha=0.5)
        self.zmp_t, = self.ax_t.plot([], [], "o", color="k", ms=5, label="ZMP")
        self.zmp0_t, = self.ax_t.plot([], [], "x", color="k", ms=7, label="nominal ZMP 0_zmp")
        self.ax_t.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2)
        self.text = fig.suptitle(title)
        fig.subplots_adjust(top=0.84, bottom=0.14, left=0.05, right=0.98, wspace=0.25)

    def moving(self) -> list:
        """Every artist :meth:`draw` changes (blitted over a fixed background)."""
        return [*(ln for ln, *_ in self.lines), self.ground_f, self.poly_s, self.poly_f,
                self.zmp_s, self.zmp_f, self.poly_t, self.z1_t, *self.feet_t, self.trail_t,
                self.zmp_t, self.zmp0_t, self.text]

    def draw(self, k: int) -> None:
        """Move every artist to /tf sample ``k``."""
        for ln, a, b, axes in self.lines:
            p, q = self.links[a][k], self.links[b][k]
            ln.set_data([p[axes[0]], q[axes[0]]], [p[axes[1]], q[axes[1]]])
        r = self.rows[k]
        row = self.m.iloc[r]
        pelvis = self.links["pelvis"][k] if "pelvis" in self.links else np.zeros(3)
        self.ground_f.set_ydata(_ground_z(self.n, pelvis[0], self.ys))
        hull, z1 = _polygons(row, self.z1_margin)
        zx, zy = float(row["zmp_x"]), float(row["zmp_y"])
        if len(hull):
            self.poly_t.set_xy(hull)
            xr = np.array([hull[:, 0].min(), hull[:, 0].max()])
            yr = np.array([hull[:, 1].min(), hull[:, 1].max()])
            self.poly_s.set_data(xr, _ground_z(self.n, xr, zy if math.isfinite(zy) else 0.0))
            self.poly_f.set_data(yr, _ground_z(self.n, zx if math.isfinite(zx) else 0.0, yr))
        else:
            self.poly_t.set_xy(np.zeros((1, 2)))
            self.poly_s.set_data([], [])
            self.poly_f.set_data([], [])
        loop = np.vstack([z1, z1[:1]]) if len(z1) else np.zeros((0, 2))
        self.z1_t.set_data(loop[:, 0], loop[:, 1])
        for f, side in enumerate(("left", "right")):
            c = np.array([(row[f"corner_x_{side}_{i}"], row[f"corner_y_{side}_{i}"])
                          for i in (1, 2, 4, 3, 1)], float)
            self.feet_t[f].set_data(c[:, 0], c[:, 1])
            self.feet_t[f].set_alpha(1.0 if float(row[f"fz_{side}"]) > CONTACT_MIN_N else 0.3)
        if math.isfinite(zx) and math.isfinite(zy):
            gz = float(_ground_z(self.n, zx, zy))
            self.zmp_s.set_data([zx], [gz])
            self.zmp_f.set_data([zy], [gz])
            self.zmp_t.set_data([zx], [zy])
        else:
            for art in (self.zmp_s, self.zmp_f, self.zmp_t):
                art.set_data([], [])
        lo = max(0, r - 500)
        self.trail_t.set_data(self.m["zmp_x"].to_numpy()[lo:r + 1],
                              self.m["zmp_y"].to_numpy()[lo:r + 1])
        self.zmp0_t.set_data([row["zmp0_x"]], [row["zmp0_y"]])
        self.text.set_text(f"{self.title}\nt = {self.t[k]:.3f} s, measured support "
                           f"{row['support']}, nominal phase {row['phase']}")


def run_animation(folder: Path, m: pd.DataFrame, cfg: dict, label: str) -> list[Path]:
    """Write the GIF and the touch-down frames of a run folder; returns their paths (none when
    the folder has no /tf)."""
    from bipedrl.recording.steps import steps_from_frame
    from bipedrl.report.gait_figures import tf_links, with_extras
    from bipedrl.robot.params import RobotParams

    mcap = folder / "log.mcap"
    if not mcap.is_file():
        return []
    try:
        t, P, Q = tf_links(mcap)
    except FileNotFoundError:
        return []
    if len(t) < 2:
        return []
    links = with_extras(P, Q, RobotParams())
    terrain = cfg.get("terrain", {})
    normal = ground_normal(float(terrain.get("slope_x_deg", 0.0)),
                           float(terrain.get("slope_y_deg", 0.0)))
    z1 = float(cfg.get("balance", {}).get("z1_margin", 0.025))
    dt_tf = float(np.median(np.diff(t)))
    step = max(1, int(round(1.0 / (FPS * dt_tf))), int(math.ceil(len(t) / MAX_FRAMES)))
    speed = step * dt_tf * FPS
    title = f"{label}" + (f" (played {speed:.1f}× real time)" if speed > 1.05 else "")
    scene = StickScene(links, t, m, normal, z1, title)
    figs = folder / "figures"
    figs.mkdir(parents=True, exist_ok=True)
    tds = steps_from_frame(m)
    # the frame at each measured touch-down: the first /tf sample at or after it (the frame
    # shows the foot in contact)
    at = [int(min(np.searchsorted(t, s["t_touchdown_s"] - 1e-9), len(t) - 1)) for s in tds]
    out = [figs / f"anim_touchdown_{s['step']:02d}.png" for s in tds]
    gif = figs / "animation.gif"
    try:
        for path, image in zip(out, blitted(scene, at, TOUCHDOWN_DPI), strict=True):
            image.save(path, format="PNG")
        write_gif(scene, range(0, len(t), step), gif)
    finally:
        plt.close(scene.fig)
    return [gif, *out]


def blitted(scene: StickScene, frames, dpi: float):
    """RGB images (PIL) of ``scene`` at the /tf samples ``frames``, at ``dpi``. Blitting: the
    axes, ticks and labels are drawn once; each frame redraws only the moving artists over
    that background (≈ 40× faster than a full draw per frame)."""
    from PIL import Image

    fig = scene.fig
    fig.set_dpi(dpi)
    moving = scene.moving()
    for art in moving:
        art.set_animated(True)
    try:
        fig.canvas.draw()  # the background: everything but the moving artists
        canvas: Any = fig.canvas
        background = canvas.copy_from_bbox(fig.bbox)
        for k in frames:
            check_interrupt()  # a dropped Ctrl-C (module bipedrl.interrupts) stops here
            canvas.restore_region(background)
            scene.draw(k)
            for art in moving:
                fig.draw_artist(art)
            yield Image.frombuffer("RGBA", canvas.get_width_height(),
                                   bytes(canvas.buffer_rgba()), "raw", "RGBA", 0,
                                   1).convert("RGB")
    finally:
        for art in moving:
            art.set_animated(False)


def write_gif(scene: StickScene, frames: range, path: Path) -> None:
    """The GIF of ``scene`` at the /tf samples ``frames`` (:func:`blitted`, at
    :data:`GIF_DPI`), played at :data:`FPS`: a 10-step walk's 265 frames in seconds, not
    minutes. Frames share one palette (the first frame's, 64 colours). Written to a temporary
    file renamed into place; progress through tqdm on a terminal."""
    import os

    from PIL import Image

    from bipedrl.progress import bar as progress_bar

    images: list = []
    palette = None
    bar = progress_bar(total=len(frames), desc="animation.gif", unit="frame")
    try:
        for rgb in blitted(scene, frames, GIF_DPI):
            if palette is None:
                palette = rgb.quantize(colors=64, method=Image.Quantize.MEDIANCUT)
                images.append(palette)
            else:
                images.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
            bar.update(1)
    finally:
        bar.close()
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                       duration=int(round(1000 / FPS)), loop=0, optimize=False)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
