"""Regression of the paper's experiments: run every experiment in conf/experiment with a fixed
seed and compare its summary.csv with tests/regression/baseline.csv.

    python tests/regression/compare.py            # run + compare (exit 1 on a difference)
    python tests/regression/compare.py --update   # run + rewrite the baseline
    python tests/regression/compare.py stand topple   # only these experiments

Tolerances (TOL below) allow for floating-point differences between machines (PyBullet and
BLAS are deterministic on one machine, not bit-identical across CPUs); status and fell must
match exactly; timing columns are never compared.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[2]
BASELINE = Path(__file__).with_name("baseline.csv")
EXACT = ("status", "fell")
# column -> (absolute, relative) tolerance
TOL: dict[str, tuple[float, float]] = {
    "duration_s": (0.002, 0.0),
    "fall_time_s": (0.05, 0.0),
    "zmp_err_rms_x": (0.002, 0.05),
    "zmp_err_rms_y": (0.002, 0.05),
    "zmp_err_max": (0.005, 0.1),
    "safety_zone_fraction": (0.02, 0.0),
    "min_zmp_margin": (0.003, 0.0),
    "dq_rms_final": (1e-3, 0.1),
    "dqd_rms_final": (1e-2, 0.1),
    "fz_mean_last_s": (1.0, 0.005),
    "step_length_m": (1e-3, 0.0),
    "step_period_s": (1e-3, 0.0),
    "robot_mass_kg": (1e-6, 0.0),
}
# experiments too long for the regression budget run shortened (override list)
OVERRIDES: dict[str, list[str]] = {"toy_balance": ["episodes=10"], "slope_learn": ["episodes=3"]}


def experiments() -> list[str]:
    """Every experiment file but the sweep experiments (those carrying ``hydra.sweeper.params``:
    a grid of runs, not one; their single run is another experiment's, e.g. robust_slopes is
    flat_walk's walk)."""
    return sorted(p.stem for p in (ROOT / "conf" / "experiment").glob("*.yaml")
                  if "sweeper:" not in p.read_text())


def run_one(name: str, tmp: Path) -> pd.Series:
    out = tmp / name
    cmd = [sys.executable, "-m", "bipedrl", "run", f"experiment={name}", "seed=0",
           f"hydra.run.dir={out}", "recording.progress=off", *OVERRIDES.get(name, [])]
    subprocess.run(cmd, check=True, cwd=tmp, timeout=1800)
    return pd.read_csv(out / "summary.csv").iloc[0]


def close(a: object, b: object, tol: tuple[float, float]) -> bool:
    fa, fb = float(a), float(b)  # type: ignore[arg-type]
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) and math.isnan(fb)
    return abs(fa - fb) <= tol[0] + tol[1] * abs(fb)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="experiments (default: all in conf/experiment)")
    ap.add_argument("--update", action="store_true", help="rewrite the baseline")
    a = ap.parse_args()
    names = a.names or experiments()
    with tempfile.TemporaryDirectory() as d:
        rows = {n: run_one(n, Path(d)) for n in names}
    new = pd.DataFrame(rows.values())
    if a.update:
        old = pd.read_csv(BASELINE) if BASELINE.exists() else new.iloc[0:0]
        keep = old[~old["experiment"].isin(new["experiment"])]
        pd.concat([keep, new]).sort_values("experiment").to_csv(BASELINE, index=False)
        print(f"baseline written: {BASELINE} ({len(new)} experiments)")
        return 0
    base = pd.read_csv(BASELINE).set_index("experiment")
    bad = []
    for name, got in rows.items():
        exp_name = got["experiment"]
        if exp_name not in base.index:
            bad.append(f"{name}: not in the baseline (run with --update)")
            continue
        want = base.loc[exp_name]
        for col in EXACT:
            if str(got[col]) != str(want[col]):
                bad.append(f"{name}.{col}: {got[col]} != baseline {want[col]}")
        for col, tol in TOL.items():
            if not close(got[col], want[col], tol):
                bad.append(f"{name}.{col}: {got[col]} vs baseline {want[col]} (tol {tol})")
        print(f"{name}: {'ok' if not any(b.startswith(name) for b in bad) else 'DIFFERS'}")
    for b in bad:
        print("  " + b)
    print(f"{len(rows) - len({b.split('.')[0].split(':')[0] for b in bad})} passed, "
          f"{len({b.split('.')[0].split(':')[0] for b in bad})} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
