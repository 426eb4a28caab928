"""The reach of the residual's action (issue 28): constant actions on a walk through the env.

    python scripts/residual_probe.py OUT_DIR [--experiment slope_walk] [--ankle-max 0.005,...]
    python scripts/residual_probe.py OUT_DIR --pushes 8,10,12,14,20 [--gain 1.0]

Runs ``bipedrl/BipedWalk-v0`` (``hybrid``) once per constant action (zero; both ankles'
pitch or roll at +1 or −1 of the bound; p_d x at ±1) and, for each ``--ankle-max`` bound, both
pitches at +1, recording each into OUT_DIR/<name>/. Prints the |ZMP error| RMS of the standing
before the first step (t < t_stand), of the rest, and of the whole walk, in mm: what a
residual on these inputs can and cannot move.

``--pushes``: the flat walk of ``robust_push_walk`` with a sagittal push of each impulse (N·s)
at phases 0, 0.25, 0.5, 0.75 of the 4th single support, under zero action and under a hand-made
feedback residual (both ankle pitches at ``gain`` × the observed DCM error x ÷ 0.05 m, i.e. the
bound at 50 mm): whether any residual on these inputs stands a push ``hybrid`` falls on (what a
learner can find at best is not less).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from bipedrl.config import compose
from bipedrl.control.residual import ACTION_NAMES, OBS_NAMES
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


PHASES = (0.0, 0.25, 0.5, 0.75)
"""Phases of the 4th single support the pushes fall at (as ``bipedrl.learn.compare``)."""


def push_probe(out: Path, impulse: float, phase: float, gain: float) -> str:
    """One push walk under zero action and under the DCM feedback of the module docstring."""
    i_dcm = OBS_NAMES.index("dcm_err_x")
    cells = []
    for k in (0.0, gain):  # zero action, then the feedback
        cfg = compose(["experiment=robust_push_walk", "controller=hybrid", "recording.mcap=false",
                       "recording.progress=off", f"disturbance.test_push.impulse={impulse}",
                       f"disturbance.test_push.phase={phase}",
                       "disturbance.test_push.direction=sagittal"])
        env = BipedWalkEnv(config=cfg)
        obs, _ = env.reset(seed=0)
        while True:
            a = np.zeros(len(ACTION_NAMES))
            a[[2, 4]] = np.clip(k * obs[i_dcm], -1.0, 1.0)  # ankle pitch left, right
            obs, _, term, trunc, info = env.step(a)
            if term or trunc:
                break
        env.close()
        cells.append(f"{info['status']} {info['t']:.2f} s")
    return f"| {impulse:g} | {phase:g} | {cells[0]} | {cells[1]} |"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python scripts/residual_probe.py")
    p.add_argument("out", type=Path)
    p.add_argument("--experiment", default="slope_walk")
    p.add_argument("--ankle-max", default="", help="comma-separated bounds (rad) for pitch+")
    p.add_argument("--pushes", default="", help="comma-separated sagittal impulses (N·s)")
    p.add_argument("--gain", type=float, default=1.0, help="of the DCM feedback (--pushes)")
    a = p.parse_args(argv)
    if a.pushes:
        print("| impulse N·s | phase | zero action | DCM feedback on the ankle pitches |")
        print("|---|---|---|---|")
        for imp in (float(x) for x in a.pushes.split(",")):
            for ph in PHASES:
                print(push_probe(a.out, imp, ph, a.gain), flush=True)
        return 0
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
