"""Side by side: the same runs on PyBullet and MuJoCo (issue 29), from two run folders each.

    python scripts/compare_engines.py <pybullet run folder> <mujoco run folder> [...pairs]

Prints, for each pair: status and fall time, ZMP error RMS x / y (summary.csv), the largest
difference of the touch-down times (steps.csv), and the largest differences over time of the
ZMP, the COM and the sole forces (metrics.csv, common rows). Reads only the run folders.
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
        n = min(len(ta), len(tb))
        dt = np.abs(ta.t_touchdown_s.to_numpy()[:n] - tb.t_touchdown_s.to_numpy()[:n])
        out["steps"] = f"{len(ta)} / {len(tb)}"
        out["touchdown_max_diff_ms"] = float(np.nanmax(dt) * 1e3) if n else np.nan
        out["peak_fz_N"] = (f"{ta.peak_fz.max():.0f} / {tb.peak_fz.max():.0f}")
    ma, mb = (pd.read_csv(p / "metrics.csv") for p in (a, b))
    n = min(len(ma), len(mb))
    for cols, name, scale in ((["zmp_x", "zmp_y"], "zmp_max_diff_mm", 1e3),
                              (["com_x", "com_y", "com_z"], "com_max_diff_mm", 1e3),
                              (["fz_left", "fz_right"], "fz_max_diff_N", 1.0)):
        d = np.abs(ma[cols].to_numpy()[:n] - mb[cols].to_numpy()[:n])
        out[name] = float(np.nanmax(d) * scale)
    return out


def main(argv: list[str]) -> None:
    pairs = [(Path(argv[i]), Path(argv[i + 1])) for i in range(0, len(argv) - 1, 2)]
    rows = [compare(a, b) for a, b in pairs]
    print(pd.DataFrame(rows).T.to_string(header=False) if rows else __doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
