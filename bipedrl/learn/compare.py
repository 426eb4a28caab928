"""A trained residual against ``hybrid`` on conditions held out of training (issue 28).

    python -m bipedrl.learn.compare POLICY.zip OUT_DIR [--cases slope_walk,slopes,pushes,model]
                                    [--controllers hybrid,hybrid_residual]

Each case is one ``bipedrl run`` (:func:`bipedrl.experiment.run.run`, the real loop) under
``hybrid`` and under ``hybrid_residual`` with ``controller.residual.load=POLICY``; the table
(``comparison.csv``, ``comparison.md``) has each run's status and whole-walk ZMP error RMS
(x, y and |e|). The training ranges of ``train_residual`` are |γ1| ≤ 3°, |γ2| ≤ 2°, pushes
≤ 10 N·s, model mass ×0.9–1.1: the held-out cases lie outside them.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

CASES: dict[str, list[tuple[str, list[str]]]] = {
    "slope_walk": [("slope_walk (3°, 2°)", ["experiment=slope_walk"])],
    "slopes": [(f"slope ({gx}°, {gy}°)", ["experiment=robust_slopes", f"terrain.slope_x_deg={gx}",
                                          f"terrain.slope_y_deg={gy}"])
               for gx, gy in ((5, 0), (4, 2), (-4, -2), (3, -3))],
    "pushes": [(f"flat walk, 20 N·s sagittal at phase {ph} of step 3",
                ["experiment=robust_push_walk", "disturbance.test_push.impulse=20",
                 f"disturbance.test_push.phase={ph}", "disturbance.test_push.direction=sagittal"])
               for ph in (0, 0.25, 0.5, 0.75)],
    "model": [(f"slope_walk, model mass ×{m}", ["experiment=slope_walk",
                                                f"robot.model_mass_scale={m}"])
              for m in (0.85, 1.15)],
}
"""The held-out cases by group (overrides of ``bipedrl run``)."""


def compare(policy: str, out: str | Path, groups: list[str],
            controllers: tuple[str, ...] = ("hybrid", "hybrid_residual")) -> pd.DataFrame:
    """Run the cases of ``groups`` under ``controllers`` into ``out``; the table's rows."""
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    out = Path(out)
    rows = []
    for g in groups:
        for i, (label, ov) in enumerate(CASES[g]):
            for ctrl in controllers:
                extra = [f"controller.residual.load={policy}"] if ctrl == "hybrid_residual" \
                    else []
                cfg = compose([*ov, f"controller={ctrl}", *extra, "recording.mcap=false",
                               "recording.progress=off"])
                s = run(cfg, out / f"{g}_{i}_{ctrl}", in_process_writer=True)
                rows.append({"case": label, "controller": ctrl, "status": s["status"],
                             "fall_time_s": s["fall_time_s"],
                             "zmp_err_rms_x": s["zmp_err_rms_x"],
                             "zmp_err_rms_y": s["zmp_err_rms_y"],
                             "zmp_err_rms": math.hypot(s["zmp_err_rms_x"], s["zmp_err_rms_y"]),
                             "loop_us_per_step": s["loop_us_per_step"]})
                pd.DataFrame(rows).to_csv(out / "comparison.csv", index=False)
    df = pd.DataFrame(rows)
    lines = ["| case | controller | status | ZMP error RMS x / y / abs (mm) |", "|---|---|---|---|"]
    for r in rows:
        mm = [1e3 * float(r[k]) for k in ("zmp_err_rms_x", "zmp_err_rms_y", "zmp_err_rms")]
        lines.append(f"| {r['case']} | {r['controller']} | {r['status']} | {mm[0]:.1f} / "
                     f"{mm[1]:.1f} / {mm[2]:.1f} |")
    (out / "comparison.md").write_text("\n".join(lines) + "\n")
    return df


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bipedrl.learn.compare")
    p.add_argument("policy")
    p.add_argument("out", type=Path)
    p.add_argument("--cases", default=",".join(CASES))
    p.add_argument("--controllers", default="hybrid,hybrid_residual")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    df = compare(a.policy, a.out, a.cases.split(","), tuple(a.controllers.split(",")))
    print((a.out / "comparison.md").read_text())
    return 0 if len(df) else 1


if __name__ == "__main__":
    raise SystemExit(main())
