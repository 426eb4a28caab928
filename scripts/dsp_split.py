"""Where the double-support error |ZMP − p_d| is made (issue 27, item 2): the landing bounce or
the weight transfer's lag.

    python scripts/dsp_split.py RUN_DIR [RUN_DIR ...] [--bounce 0.05] [--plot T0 OUT.png]

Reads only a run folder (metrics.csv, steps.csv). For the measured double support within
``--span`` s after each touch-down of steps.csv it prints the RMS of |ZMP − p_d|, the share of
its square made in the first ``--bounce`` s after the touch-down (the strike and the body's
ring on the pads) and the RMS and mean of the rest (the lag: ZMP behind p_d along the walk is a
negative x), in mm; the number of touch-downs (a foot that bounces off lands twice); the
largest summed sole force and strike (steps.csv ``peak_fz``), N and m·g. ``--plot`` draws
ZMP, p_d and 0_zmp (x, y), the sole forces and the error from T0 − 0.1 s to T0 + 0.3 s.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

G = 9.81


def split(run: Path, span: float, bounce: float) -> dict:
    """The numbers of the module docstring for one run folder (lengths in m, forces in N)."""
    m = pd.read_csv(run / "metrics.csv")
    st = pd.read_csv(run / "steps.csv")
    mass = float(pd.read_csv(run / "summary.csv").robot_mass_kg.iloc[0])
    t = m.t.to_numpy()
    double = (m.support == "double").to_numpy()
    ex = (m.zmp_x - m.zmpd_x).to_numpy()
    ey = (m.zmp_y - m.zmpd_y).to_numpy()
    e2 = ex ** 2 + ey ** 2
    early = np.zeros(len(t), bool)
    walk = np.zeros(len(t), bool)
    for td in st.t_touchdown_s.to_numpy():
        early |= (t >= td) & (t < td + bounce)
        walk |= (t >= td) & (t < td + span)
    w, late = double & walk, double & walk & ~early
    fsum = (m.fz_left + m.fz_right).to_numpy()
    return {"rms": float(np.sqrt(e2[w].mean())),
            "bounce_share": float(e2[w & early].sum() / e2[w].sum()),
            "rms_rest": float(np.sqrt(e2[late].mean())), "mean_x_rest": float(ex[late].mean()),
            "mean_y_rest": float(ey[late].mean()), "touchdowns": len(st),
            "steps_mean": float(np.nanmean(st.zmp_err_rms_dsp_pd)),
            "f_sum_max": float(fsum.max()), "strike": float(st.peak_fz.max()),
            "mg": mass * G}


def plot(run: Path, t0: float, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = pd.read_csv(run / "metrics.csv")
    m = m[(m.t > t0 - 0.1) & (m.t < t0 + 0.3)]
    t = (m.t - t0) * 1e3
    fig, ax = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    for a, c in zip(ax[:2], "xy", strict=True):
        a.plot(t, m[f"zmp_{c}"], label="ZMP")
        a.plot(t, m[f"zmpd_{c}"], label="p_d")
        a.plot(t, m[f"zmp0_{c}"], "--", label="0_zmp")
        a.set_ylabel(f"{c} [m]")
        a.legend()
        a.grid()
    ax[2].plot(t, m.fz_left, label="fz_left")
    ax[2].plot(t, m.fz_right, label="fz_right")
    ax[2].plot(t, m.fz_left + m.fz_right, label="sum")
    ax[2].set_ylabel("N")
    ax[2].legend()
    ax[2].grid()
    ax[3].plot(t, 1e3 * (m.zmp_x - m.zmpd_x), label="ZMP − p_d, x")
    ax[3].plot(t, 1e3 * (m.zmp_y - m.zmpd_y), label="ZMP − p_d, y")
    ax[3].fill_between(t, -50, 100 * (m.support == "double"), alpha=0.15,
                       label="measured double support")
    ax[3].set_ylabel("mm")
    ax[3].set_xlabel(f"ms from t = {t0} s")
    ax[3].legend()
    ax[3].grid()
    fig.tight_layout()
    fig.savefig(out, dpi=70)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--span", type=float, default=0.25, help="s after each touch-down")
    ap.add_argument("--bounce", type=float, default=0.05, help="s after each touch-down")
    ap.add_argument("--plot", nargs=2, metavar=("T0", "OUT"))
    a = ap.parse_args()
    for run in a.runs:
        r = split(run, a.span, a.bounce)
        print(f"{run}: DSP |ZMP - p_d| RMS {1e3 * r['rms']:.1f} mm, "
              f"{100 * r['bounce_share']:.0f} % of its square in the first "
              f"{1e3 * a.bounce:.0f} ms; "
              f"the rest {1e3 * r['rms_rest']:.1f} mm RMS, mean x {1e3 * r['mean_x_rest']:+.1f} "
              f"y {1e3 * r['mean_y_rest']:+.1f} mm | steps.csv: {r['touchdowns']} touch-downs, "
              f"zmp_err_rms_dsp_pd mean {1e3 * r['steps_mean']:.1f} mm | summed force max "
              f"{r['f_sum_max']:.0f} N ({r['f_sum_max'] / r['mg']:.2f} m·g), strike "
              f"{r['strike']:.0f} N ({r['strike'] / r['mg']:.2f} m·g)")
        if a.plot:
            plot(run, float(a.plot[0]), Path(a.plot[1]))


if __name__ == "__main__":
    main()
