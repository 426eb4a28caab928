"""Side by side: the same runs on PyBullet and MuJoCo (issue 29), from two run folders each.

    python scripts/compare_engines.py <pybullet run folder> <mujoco run folder> [...pairs]
    python scripts/compare_engines.py --sweep <pybullet sweep folder> <mujoco sweep folder>

Prints, for each pair: status and fall time, ZMP error RMS x / y (summary.csv), the largest
difference of the touch-down times (steps.csv), and the largest differences over time of the
ZMP, the COM and the sole forces (metrics.csv, common rows). With ``--sweep``: the jobs of two
sweeps matched by (γ1, γ2, seed), the cells (γ1, γ2) where the engines' outcomes differ, and
the spread of the ZMP error RMS between engines. Reads only the run folders.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd


def compare(a: Path, b: Path) -> dict[str, object]:
    sa, sb = (pd.read_csv(p / "summary.csv").iloc[0] for p in (a, b))
    out: dict[str, object] = {"run": a.name, "status": f"{sa.status} / {sb.status}",
                              "fall_time_s": f"{sa.fall_time_s} / {sb.fall_time_s}"}
    for k in ("zmp_err_rms_x", "zmp_err_rms_y"):
        x, y = float(sa[k]), float(sb[k])
        out[f"{k}_mm"] = f"{1e3 * x:.2f} / {1e3 * y:.2f} ({100 * (y / x - 1):+.2f} %)"
    if (a / "steps.csv").is_file() and (b / "steps.csv").is_file():
        ta, tb = (pd.read_csv(p / "steps.csv") for p in (a, b))
        out["steps"] = f"{len(ta)} / {len(tb)}"
        n = min(len(ta), len(tb))
        dt = np.abs(ta.t_touchdown_s.to_numpy()[:n] - tb.t_touchdown_s.to_numpy()[:n])
        out["touchdown_max_diff_ms (row by row)"] = float(np.nanmax(dt) * 1e3) if n else np.nan
        # each touch-down of A matched to B's nearest of the same foot: a re-touch-down (a
        # foot bouncing on the pad) on one engine only shifts the rows, not the walk
        near = []
        for foot, t in zip(ta.foot, ta.t_touchdown_s, strict=True):
            tt = tb.t_touchdown_s[tb.foot == foot].to_numpy()
            near.append(np.abs(tt - t).min() if tt.size else np.nan)
        near_a = np.array(near)
        out["touchdowns within 10 ms (A in B)"] = f"{int((near_a <= 0.0105).sum())} / {len(ta)}"
        ok = near_a[near_a <= 0.0105]
        out["touchdown_max_diff_ms (matched)"] = float(ok.max() * 1e3) if ok.size else np.nan
        out["peak_fz_N"] = (f"{ta.peak_fz.max():.0f} / {tb.peak_fz.max():.0f}")
    ma, mb = (pd.read_csv(p / "metrics.csv") for p in (a, b))
    n = min(len(ma), len(mb))
    for cols, name, scale in ((["zmp_x", "zmp_y"], "zmp_max_diff_mm", 1e3),
                              (["com_x", "com_y", "com_z"], "com_max_diff_mm", 1e3),
                              (["fz_left", "fz_right"], "fz_max_diff_N", 1.0)):
        d = np.abs(ma[cols].to_numpy()[:n] - mb[cols].to_numpy()[:n])
        out[name] = float(np.nanmax(d) * scale)
    return out


def _jobs(sweep: Path) -> pd.DataFrame:
    rows = [pd.read_csv(p).iloc[0] for p in sorted(sweep.glob("*/summary.csv"))]
    df = pd.DataFrame(rows)
    return df.set_index(["slope_x_deg", "slope_y_deg", "seed"]).sort_index()


def compare_sweeps(a: Path, b: Path) -> None:
    ja, jb = _jobs(a), _jobs(b)
    both = ja.index.intersection(jb.index)
    print(f"jobs: {len(ja)} / {len(jb)}, matched {len(both)}")
    fa, fb = ja.loc[both, "fell"].astype(str), jb.loc[both, "fell"].astype(str)
    print(f"fell: {(fa == 'True').sum()} / {(fb == 'True').sum()}")
    cells = pd.DataFrame({"fell_a": fa == "True", "fell_b": fb == "True",
                          "t_a": ja.loc[both, "fall_time_s"], "t_b": jb.loc[both, "fall_time_s"]})
    differ = cells[cells.fell_a != cells.fell_b]
    print(f"jobs whose outcome differs: {len(differ)}")
    if len(differ):
        print(differ.to_string())
    same = cells[(cells.fell_a == cells.fell_b) & cells.fell_a]
    if len(same):
        dt = (same.t_a - same.t_b).abs()
        print(f"fall time |Δ| over the {len(same)} jobs falling on both: max {dt.max():.3f} s, "
              f"median {dt.median():.3f} s")
    ok = cells.index[~cells.fell_a & ~cells.fell_b]
    for k in ("zmp_err_rms_x", "zmp_err_rms_y"):
        r = jb.loc[ok, k] / ja.loc[ok, k] - 1
        print(f"{k} (jobs standing on both, {len(ok)}): MuJoCo/PyBullet − 1 within "
              f"[{100 * r.min():+.3f}, {100 * r.max():+.3f}] %")


def main(argv: list[str]) -> None:
    if argv[:1] == ["--sweep"]:
        compare_sweeps(Path(argv[1]), Path(argv[2]))
        return
    pairs = [(Path(argv[i]), Path(argv[i + 1])) for i in range(0, len(argv) - 1, 2)]
    rows = [compare(a, b) for a, b in pairs]
    print(pd.DataFrame(rows).T.to_string(header=False) if rows else __doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
