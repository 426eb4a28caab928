"""Headroom of the residual on slopes (issue 28 (b)): constant offsets, per slope, before training.

    python scripts/residual_headroom.py [--slopes="3,2;-2,-1;..."] [--pitch=-10,-5,5,10]
        [--roll=...] [--pd-x=...] [--pd-y=...] [--from-t 0.0] [--until-t inf] [--csv OUT.csv]

Runs the 10-step slope walk (``slope_walk`` under ``hybrid``, ``bipedrl/BipedWalk-v0``) once
per slope (γ1, γ2 in degrees) and per constant residual: both ankle pitches at ``pitch`` mrad,
both rolls at ``roll`` mrad, p_d offset by (``pd_x``, ``pd_y``) mm, held over the env steps
that start in [``--from-t``, ``--until-t``) s (zero outside). The bounds are widened to the
grid's largest values so a value is reached whatever ``controller.residual`` says. The grid is
one axis at a time around zero (each list varied with the others at 0), plus the combinations
of ``--combos "pitch,roll,pd_x,pd_y;..."``. Prints per run: the status, the whole-walk ZMP
error RMS x / y (mm, metrics.csv's zmp_err), that of the part from 0.3 s on (past the settling
of the start pose on the slope) and of the part before, and the ratios to zero action on the
same slope: what a policy that sees the slope reaches at least with a constant action.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from bipedrl.config import compose
from bipedrl.control.residual import OBS_NAMES
from bipedrl.envs.biped_walk import BipedWalkEnv
from bipedrl.recording.balance import derive_balance
from bipedrl.recording.columns import COL


def walk(slope: tuple[float, float], mrad: tuple[float, float], mm: tuple[float, float],
         window: tuple[float, float], extra: list[str],
         feedback: tuple[float, float] = (0.0, 0.0)) -> dict:
    """One walk on ``slope`` with the constant residual (ankle pitch, roll in mrad; p_d x, y in
    mm) within ``window`` (s: from, until): the status and the ZMP error RMS (mm) of the whole
    walk, of t ≥ 0.3 s and of t < 0.3 s. ``feedback`` (k_x, k_y) adds to both ankle pitches
    k_x and to both rolls k_y times the observed ZMP error (measured − 0_zmp) ÷ 50 mm, in units
    of the bound (the default 5 mrad): a policy of the observation at its simplest."""
    ankle = max(1e-3, *(abs(v) for v in mrad)) * 1e-3
    pd = max(1e-3, *(abs(v) for v in mm)) * 1e-3
    cfg = compose(["experiment=slope_walk", "controller=hybrid", "recording.mcap=false",
                   "recording.progress=off", f"terrain.slope_x_deg={slope[0]}",
                   f"terrain.slope_y_deg={slope[1]}", f"controller.residual.ankle_max={ankle}",
                   f"controller.residual.pd_max={pd}", *extra])
    a = np.array([mm[0] * 1e-3 / pd, mm[1] * 1e-3 / pd, mrad[0] * 1e-3 / ankle,
                  mrad[1] * 1e-3 / ankle, mrad[0] * 1e-3 / ankle, mrad[1] * 1e-3 / ankle])
    if any(feedback):
        cfg = compose(["experiment=slope_walk", "controller=hybrid", "recording.mcap=false",
                       "recording.progress=off", f"terrain.slope_x_deg={slope[0]}",
                       f"terrain.slope_y_deg={slope[1]}", *extra])
    env = BipedWalkEnv(config=cfg)
    obs, _ = env.reset(seed=0)
    t = 0.0
    ix = OBS_NAMES.index("zmp_err_x")
    while True:
        act = a if window[0] <= t < window[1] else np.zeros(6)
        if any(feedback):
            fb = np.clip(np.array(feedback) * obs[ix:ix + 2], -1.0, 1.0)
            act = np.array([0.0, 0.0, fb[0], fb[1], fb[0], fb[1]])
        obs, _, term, trunc, info = env.step(act)
        t = info["t"]
        if term or trunc:
            break
    m = env._agent.rows.copy()  # the episode's rows (the env keeps them), nan past its end
    env.close()
    m = m[np.isfinite(m[:, COL["t"]])]
    derive_balance(m, cfg.balance.z1_margin, cfg.balance.zmp_error_limit)
    e = m[:, [COL["zmp_err_x"], COL["zmp_err_y"]]]
    k = np.isfinite(e).all(1)
    late = k & (m[:, COL["t"]] >= 0.3)
    early = k & (m[:, COL["t"]] < 0.3)
    sq, sq_late, sq_early = (e[k] ** 2).mean(0), (e[late] ** 2).mean(0), (e[early] ** 2).mean(0)
    return {"status": info.get("status", "?"), "t_end": t,
            "x": 1e3 * math.sqrt(sq[0]), "y": 1e3 * math.sqrt(sq[1]),
            "x_late": 1e3 * math.sqrt(sq_late[0]), "y_late": 1e3 * math.sqrt(sq_late[1]),
            "x_early": 1e3 * math.sqrt(sq_early[0]), "y_early": 1e3 * math.sqrt(sq_early[1])}


def floats(s: str) -> list[float]:
    return [float(v) for v in s.split(",") if v != ""]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python scripts/residual_headroom.py")
    p.add_argument("--slopes", default="3,2", help="γ1,γ2 pairs (deg) separated by ;")
    p.add_argument("--pitch", default="", help="mrad, both ankle pitches")
    p.add_argument("--roll", default="", help="mrad, both ankle rolls")
    p.add_argument("--pd-x", default="", help="mm")
    p.add_argument("--pd-y", default="", help="mm")
    p.add_argument("--combos", default="", help="pitch,roll,pd_x,pd_y;... (mrad, mrad, mm, mm)")
    p.add_argument("--from-t", type=float, default=0.0, help="s: zero action before")
    p.add_argument("--until-t", type=float, default=math.inf, help="s: zero action after")
    p.add_argument("--feedback", default="", help="k_x,k_y;... (the walk() docstring): runs "
                   "these feedbacks in place of the constant grid")
    p.add_argument("--csv", default="")
    p.add_argument("overrides", nargs="*")
    a = p.parse_args(argv)
    grid = [(0.0, 0.0, 0.0, 0.0)]
    for i, key in enumerate(("pitch", "roll", "pd_x", "pd_y")):
        for v in floats(getattr(a, key)):
            if v != 0.0:
                c = [0.0] * 4
                c[i] = v
                grid.append(tuple(c))
    grid += [tuple(floats(c)) for c in a.combos.split(";") if c]
    fbs = [tuple(floats(f)) for f in a.feedback.split(";") if f]
    none = (0.0, 0.0)
    runs = [(grid[0], none), *((grid[0], fb) for fb in fbs)] if fbs else \
        [(g, none) for g in grid]
    out = []
    print("| γ1, γ2 ° | pitch mrad | roll mrad | p_d x mm | p_d y mm | feedback k_x, k_y | "
          "status | x / y mm | "
          "ratio | from 0.3 s x / y mm | ratio | before 0.3 s x / y mm |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s in a.slopes.split(";"):
        slope = tuple(floats(s))
        zero = None
        for g, fb in runs:
            r = walk(slope, (g[0], g[1]), (g[2], g[3]), (a.from_t, a.until_t), a.overrides, fb)
            zero = zero or r
            r.update(slope_x=slope[0], slope_y=slope[1], pitch=g[0], roll=g[1], pd_x=g[2],
                     pd_y=g[3], k_x=fb[0], k_y=fb[1])
            out.append(r)
            print(f"| {slope[0]:g}, {slope[1]:g} | {g[0]:g} | {g[1]:g} | {g[2]:g} | {g[3]:g} | "
                  f"{fb[0]:g}, {fb[1]:g} | "
                  f"{r['status']} {r['t_end']:.2f} | {r['x']:.1f} / {r['y']:.1f} | "
                  f"{r['x'] / zero['x']:.2f} / {r['y'] / zero['y']:.2f} | "
                  f"{r['x_late']:.1f} / {r['y_late']:.1f} | {r['x_late'] / zero['x_late']:.2f} / "
                  f"{r['y_late'] / zero['y_late']:.2f} | {r['x_early']:.1f} / {r['y_early']:.1f} |",
                  flush=True)
    if a.csv:
        import pandas as pd

        pd.DataFrame(out).to_csv(a.csv, index=False)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
