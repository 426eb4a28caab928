"""A trained residual against ``hybrid`` and the baselines on conditions held out of training
(issue 28).

    python -m bipedrl.learn.compare POLICY.zip OUT_DIR [--cases slope_walk,slopes,pushes,model]
        [--controllers hybrid,hybrid_residual,tracking_pi+q_ref,tracking] [--seeds 0,1,2]

Each case is one ``bipedrl run`` (:func:`bipedrl.experiment.run.run`, the real loop) per
controller of :data:`CONTROLLERS` (``hybrid_residual`` with ``controller.residual.load=POLICY``)
and seed; the table (``comparison.csv``, ``comparison.md``) has each run's status, fall time
and whole-walk ZMP error RMS (x, y and |e|), and that from :data:`SETTLE` s on (x, y: past
the start pose's settling on the slope, which no residual moves, scripts/residual_headroom.py).
The training ranges of ``train_residual`` are |γ1| ≤ 3°, |γ2| ≤ 2°, pushes ≤ 10 N·s, model
mass ×0.9–1.1: the held-out cases lie outside them, except ``slope_walk`` itself (γ1 = 3°,
γ2 = 2°: the corner of the training range).
``held_slopes``: slopes of ``train_residual_slopes`` (γ1 ∈ [−4, 4]°, γ2 ∈ [−3, 3]°, within 1°
of (3°, 2°) held out): two inside its held-out disc, two unseen draws inside its range and two
beyond it.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

CASES: dict[str, list[tuple[str, list[str]]]] = {
    "slope_walk": [("slope_walk (3°, 2°)", ["experiment=slope_walk"])],
    # the robust_slopes cells hybrid falls on (every γ1 = +5° cell, and (3°, −3°))
    "slopes": [(f"slope ({gx}°, {gy}°)", ["experiment=robust_slopes", f"terrain.slope_x_deg={gx}",
                                          f"terrain.slope_y_deg={gy}"])
               for gx, gy in ((5, -3), (5, -2), (5, 0), (5, 2), (5, 3), (3, -3))],
    "pushes": [(f"flat walk, 20 N·s sagittal at phase {ph} of step 3",
                ["experiment=robust_push_walk", "disturbance.test_push.impulse=20",
                 f"disturbance.test_push.phase={ph}", "disturbance.test_push.direction=sagittal"])
               for ph in (0, 0.25, 0.5, 0.75)],
    "held_slopes": [(f"slope ({gx}°, {gy}°)", ["experiment=slope_walk",
                                               f"terrain.slope_x_deg={gx}",
                                               f"terrain.slope_y_deg={gy}"])
                    for gx, gy in ((2.5, 2.5), (3.5, 1.5), (-2, -1), (1, -2), (5, 0), (0, -4))],
    "model": [(f"slope_walk, model mass ×{m}", ["experiment=slope_walk",
                                                f"robot.model_mass_scale={m}"])
              for m in (0.85, 1.15)],
}
"""The held-out cases by group (overrides of ``bipedrl run``)."""

SETTLE = 0.3
"""s: the start of the walk's second ZMP error RMS (``zmp_err_rms_x_settled``, ``_y_settled``),
past the start pose's settling on the slope (36 % of ``hybrid``'s squared x error on
slope_walk, 53 % of y's, and out of the residual's reach: scripts/residual_headroom.py)."""


def settled_rms(run_dir: Path) -> tuple[float, float]:
    """(x, y) ZMP error RMS of metrics.csv from :data:`SETTLE` s on, m."""
    m = pd.read_csv(run_dir / "metrics.csv", usecols=["t", "zmp_err_x", "zmp_err_y"])
    m = m[m.t >= SETTLE]
    return (math.sqrt(float((m.zmp_err_x ** 2).mean())),
            math.sqrt(float((m.zmp_err_y ** 2).mean())))

CONTROLLERS: dict[str, list[str]] = {
    "hybrid": ["controller=hybrid"],
    "hybrid_residual": ["controller=hybrid_residual"],
    "tracking_pi+q_ref": ["controller=tracking_pi", "controller.qref=true"],
    "tracking": ["controller=tracking"],
}
"""The controllers compared, by label (overrides of ``bipedrl run``)."""


def compare(policy: str, out: str | Path, groups: list[str],
            controllers: tuple[str, ...] = ("hybrid", "hybrid_residual"),
            seeds: tuple[int, ...] = (0,)) -> pd.DataFrame:
    """Run the cases of ``groups`` under ``controllers`` (labels of :data:`CONTROLLERS`) and
    ``seeds`` into ``out``; the table's rows."""
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    out = Path(out)
    rows = []
    for g in groups:
        for i, (label, ov) in enumerate(CASES[g]):
            for ctrl in controllers:
                extra = [f"controller.residual.load={policy}"] if ctrl == "hybrid_residual" \
                    else []
                for seed in seeds:
                    cfg = compose([*ov, *CONTROLLERS[ctrl], *extra, f"seed={seed}",
                                   "recording.mcap=false", "recording.progress=off"])
                    folder = out / f"{g}_{i}_{ctrl}_s{seed}"
                    s = run(cfg, folder, in_process_writer=True)
                    sx, sy = settled_rms(folder)
                    rows.append({"case": label, "controller": ctrl, "seed": seed,
                                 "status": s["status"], "fall_time_s": s["fall_time_s"],
                                 "zmp_err_rms_x": s["zmp_err_rms_x"],
                                 "zmp_err_rms_y": s["zmp_err_rms_y"],
                                 "zmp_err_rms": math.hypot(s["zmp_err_rms_x"],
                                                           s["zmp_err_rms_y"]),
                                 "zmp_err_rms_x_settled": sx, "zmp_err_rms_y_settled": sy,
                                 "loop_us_per_step": s["loop_us_per_step"]})
                    pd.DataFrame(rows).to_csv(out / "comparison.csv", index=False)
    df = pd.DataFrame(rows)
    lines = ["| case | controller | seed | status | fall s | ZMP error RMS x / y / abs (mm) | "
             f"from {SETTLE:g} s x / y (mm) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        mm = [1e3 * float(r[k]) for k in ("zmp_err_rms_x", "zmp_err_rms_y", "zmp_err_rms")]
        lines.append(f"| {r['case']} | {r['controller']} | {r['seed']} | {r['status']} | "
                     f"{float(r['fall_time_s']):.2f} | {mm[0]:.1f} / {mm[1]:.1f} / "
                     f"{mm[2]:.1f} | {1e3 * r['zmp_err_rms_x_settled']:.1f} / "
                     f"{1e3 * r['zmp_err_rms_y_settled']:.1f} |")
    (out / "comparison.md").write_text("\n".join(lines) + "\n")
    return df


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bipedrl.learn.compare")
    p.add_argument("policy")
    p.add_argument("out", type=Path)
    p.add_argument("--cases", default=",".join(CASES))
    p.add_argument("--controllers", default=",".join(CONTROLLERS))
    p.add_argument("--seeds", default="0")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    df = compare(a.policy, a.out, a.cases.split(","), tuple(a.controllers.split(",")),
                 tuple(int(x) for x in a.seeds.split(",")))
    print((a.out / "comparison.md").read_text())
    return 0 if len(df) else 1


if __name__ == "__main__":
    raise SystemExit(main())
