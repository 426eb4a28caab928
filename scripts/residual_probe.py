"""The reach of the residual's action (issue 28): constant actions on a walk through the env.

    python scripts/residual_probe.py OUT_DIR [--experiment slope_walk] [--ankle-max 0.005,...]

Runs ``bipedrl/BipedWalk-v0`` (``hybrid``) once per constant action (zero; both ankles'
pitch or roll at +1 or −1 of the bound; p_d x at ±1) and, for each ``--ankle-max`` bound, both
pitches at +1, recording each into OUT_DIR/<name>/. Prints the |ZMP error| RMS of the standing
before the first step (t < t_stand), of the rest, and of the whole walk, in mm: what a
residual on these inputs can and cannot move.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from bipedrl.config import compose
from bipedrl.envs.biped_walk import BipedWalkEnv

ACTIONS = {"zero": [0, 0, 0, 0, 0, 0], "pitch+": [0, 0, 1, 0, 1, 0],
           "pitch-": [0, 0, -1, 0, -1, 0], "roll+": [0, 0, 0, 1, 0, 1],
           "roll-": [0, 0, 0, -1, 0, -1], "pd_x+": [1, 0, 0, 0, 0, 0],
           "pd_x-": [-1, 0, 0, 0, 0, 0]}
"""Constant actions (ACTION_NAMES order: pd_x, pd_y, pitch L, roll L, pitch R, roll R)."""


def probe(out: Path, experiment: str, name: str, action: list[float],
          overrides: list[str]) -> str:
    cfg = compose([f"experiment={experiment}", "controller=hybrid", "recording.mcap=false",
                   "recording.progress=off", *overrides])
    env = BipedWalkEnv(config=cfg, record_dir=out / name)
    env.reset(seed=0)
    while True:
        _, _, term, trunc, info = env.step(np.array(action, float))
        if term or trunc:
            break
    env.close()
    m = pd.read_csv(out / name / "metrics.csv", usecols=["t", "zmp_err_x", "zmp_err_y"])
    e2 = m.zmp_err_x ** 2 + m.zmp_err_y ** 2
    stand = m.t < cfg.gait.t_stand

    def rms(mask: pd.Series) -> float:
        return 1e3 * float(np.sqrt(e2[mask].mean()))

    return (f"| {name} | {info['status']} | {m.t.iloc[-1]:.2f} | {rms(stand):.1f} | "
            f"{rms(~stand):.1f} | {rms(m.t >= 0):.1f} |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python scripts/residual_probe.py")
    p.add_argument("out", type=Path)
    p.add_argument("--experiment", default="slope_walk")
    p.add_argument("--ankle-max", default="", help="comma-separated bounds (rad) for pitch+")
    a = p.parse_args(argv)
    print("| action | status | end s | standing mm | after mm | whole walk mm |")
    print("|---|---|---|---|---|---|")
    for name, act in ACTIONS.items():
        print(probe(a.out, a.experiment, name, act, []), flush=True)
    for amax in filter(None, a.ankle_max.split(",")):
        print(probe(a.out, a.experiment, f"pitch+ at {amax} rad", ACTIONS["pitch+"],
                    [f"controller.residual.ankle_max={amax}"]), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
