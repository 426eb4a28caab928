"""The same runs on two engines side by side (issue 29): PyBullet and MuJoCo, from run folders.

:func:`compare_runs` sets one run beside the same run on the other engine (summary, steps and
metrics); :func:`compare_sweeps` matches two ``robust_slopes`` sweeps by (γ1, γ2, seed) and names
the jobs whose outcome differs. Both read only the run folders; ``bipedrl paper`` writes their
tables into ``docs/results.md``, ``scripts/compare_engines.py`` prints them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

TOUCHDOWN_MATCH_S = 0.0105
"""A touch-down of one engine is matched to the other's nearest of the same foot within this."""


def _summary(run: Path) -> pd.Series:
    return pd.read_csv(run / "summary.csv").iloc[0]


def compare_runs(a: Path, b: Path) -> dict[str, float | str]:
    """Run ``a`` (engine A) beside run ``b`` (engine B): status, fall time, ZMP error RMS, the
    touch-downs (each of A matched to B's nearest of the same foot: a bounce on one engine only
    shifts the rows of steps.csv, not the walk) and the largest differences over time of the
    ZMP, the COM and the sole forces (m, N; over the rows both have)."""
    sa, sb = _summary(a), _summary(b)
    out: dict[str, float | str] = {
        "status_a": str(sa.status), "status_b": str(sb.status),
        "fall_a_s": float(sa.fall_time_s), "fall_b_s": float(sb.fall_time_s),
        "rms_x_a": float(sa.zmp_err_rms_x), "rms_x_b": float(sb.zmp_err_rms_x),
        "rms_y_a": float(sa.zmp_err_rms_y), "rms_y_b": float(sb.zmp_err_rms_y),
        "steps_a": 0.0, "steps_b": 0.0, "touchdowns_matched": 0.0, "touchdown_max_diff_s": np.nan}
    if (a / "steps.csv").is_file() and (b / "steps.csv").is_file():
        ta, tb = (pd.read_csv(p / "steps.csv") for p in (a, b))
        near = []
        for foot, t in zip(ta.foot, ta.t_touchdown_s, strict=True):
            tt = tb.t_touchdown_s[tb.foot == foot].to_numpy()
            near.append(np.abs(tt - t).min() if tt.size else np.nan)
        d = np.array(near, float)
        ok = d[d <= TOUCHDOWN_MATCH_S]
        out.update(steps_a=float(len(ta)), steps_b=float(len(tb)),
                   touchdowns_matched=float(ok.size),
                   touchdown_max_diff_s=float(ok.max()) if ok.size else np.nan)
    ma, mb = (pd.read_csv(p / "metrics.csv") for p in (a, b))
    n = min(len(ma), len(mb))
    for cols, name in ((["zmp_x", "zmp_y"], "zmp_max_diff_m"),
                       (["com_x", "com_y", "com_z"], "com_max_diff_m"),
                       (["fz_left", "fz_right"], "fz_max_diff_N")):
        diff = np.abs(ma[cols].to_numpy()[:n] - mb[cols].to_numpy()[:n])
        out[name] = float(np.nanmax(diff)) if np.isfinite(diff).any() else np.nan
    return out


def _pct(a: float, b: float) -> str:
    return f"{100 * (b / a - 1):+.2f} %" if a and np.isfinite(a) and np.isfinite(b) else ""


def runs_markdown(pairs: list[tuple[str, Path, Path]]) -> str:
    """A table of :func:`compare_runs` over ``pairs`` (name, PyBullet run, MuJoCo run)."""
    lines = ["| run | PyBullet | MuJoCo | ZMP error RMS x / y [mm], PyBullet | MuJoCo − PyBullet "
             "x / y | touch-downs matched (≤ 10 ms) | largest touch-down Δ | largest Δ of ZMP / "
             "COM / sole force |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, a, b in pairs:
        c = compare_runs(a, b)
        td = (f"{int(c['touchdowns_matched'])} / {int(c['steps_a'])}" if c["steps_a"] else "")
        tdd = c["touchdown_max_diff_s"]
        lines.append(
            f"| {name} | {c['status_a']} | {c['status_b']} | {1e3 * float(c['rms_x_a']):.1f} / "
            f"{1e3 * float(c['rms_y_a']):.1f} | {_pct(float(c['rms_x_a']), float(c['rms_x_b']))}"
            f" / {_pct(float(c['rms_y_a']), float(c['rms_y_b']))} | {td} | "
            f"{'' if not np.isfinite(float(tdd)) else f'{1e3 * float(tdd):.0f} ms'} | "
            f"{1e3 * float(c['zmp_max_diff_m']):.2f} mm / {1e3 * float(c['com_max_diff_m']):.3f}"
            f" mm / {float(c['fz_max_diff_N']):.1f} N |")
    return "\n".join(lines)


def _sweep_jobs(sweep: Path) -> pd.DataFrame:
    rows = [pd.read_csv(p).iloc[0] for p in sorted(sweep.glob("*/summary.csv"))]
    return pd.DataFrame(rows).set_index(["slope_x_deg", "slope_y_deg", "seed"]).sort_index()


@dataclass(frozen=True)
class SweepComparison:
    """Two sweeps of the slope grid matched by (γ1, γ2, seed)."""

    jobs_a: int
    jobs_b: int
    matched: int
    fell_a: int
    fell_b: int
    differ: pd.DataFrame
    """The jobs whose outcome differs: fell_a, fell_b, t_a, t_b (fall times, s)."""
    fall_dt_max_s: float
    """The largest |Δ| of the fall times where both fell, s (nan: none did)."""
    stood_both: int
    rms_ratio_x: np.ndarray
    """B / A − 1 of the ZMP error RMS in x, over the jobs standing on both."""
    rms_ratio_y: np.ndarray
    wall_a_s: float
    """The jobs' wall times summed (summary.csv's wall_time_s), s."""
    wall_b_s: float


def compare_sweeps(a: Path, b: Path) -> SweepComparison:
    """Two sweeps of the slope grid matched by (γ1, γ2, seed): how many jobs each, how many
    fell, the jobs whose outcome differs, the spread of fall times where both fell and of the
    ZMP error RMS ratio where both stood."""
    ja, jb = _sweep_jobs(a), _sweep_jobs(b)
    both = ja.index.intersection(jb.index)
    fa = ja.loc[both, "status"].astype(str) == "fell"
    fb = jb.loc[both, "status"].astype(str) == "fell"
    cells = pd.DataFrame({"fell_a": fa, "fell_b": fb, "t_a": ja.loc[both, "fall_time_s"],
                          "t_b": jb.loc[both, "fall_time_s"]})
    fell_both = cells[cells.fell_a & cells.fell_b]
    stood = cells.index[~cells.fell_a & ~cells.fell_b]

    def ratio(k: str) -> np.ndarray:
        return (jb.loc[stood, k] / ja.loc[stood, k] - 1).to_numpy(float)

    return SweepComparison(
        len(ja), len(jb), len(both), int(fa.sum()), int(fb.sum()),
        cells[cells.fell_a != cells.fell_b],
        float((fell_both.t_a - fell_both.t_b).abs().max()) if len(fell_both) else math.nan,
        len(stood), ratio("zmp_err_rms_x"), ratio("zmp_err_rms_y"),
        float(ja["wall_time_s"].sum()), float(jb["wall_time_s"].sum()))


def sweeps_markdown(a: Path, b: Path) -> str:
    """:func:`compare_sweeps` as a paragraph and, where outcomes differ, a table of those jobs."""
    c = compare_sweeps(a, b)
    text = [f"{c.matched} jobs matched by (γ1, γ2, seed): {c.jobs_a - c.fell_a} stand "
            f"on PyBullet, {c.jobs_b - c.fell_b} on MuJoCo; the outcome differs in "
            f"{len(c.differ)}."]
    if math.isfinite(c.fall_dt_max_s):
        text.append(f"Where both fall, the fall times differ by at most "
                    f"{c.fall_dt_max_s:.3f} s.")
    if c.stood_both:
        text.append(f"Where both stand ({c.stood_both} jobs), MuJoCo's ZMP error RMS is "
                    f"PyBullet's within {100 * np.abs(c.rms_ratio_x).max():.2f} % (x) and "
                    f"{100 * np.abs(c.rms_ratio_y).max():.2f} % (y).")
    if c.wall_a_s > 0 and c.wall_b_s > 0:
        text.append(f"The jobs' wall times summed: {c.wall_a_s / 60:.1f} min on PyBullet, "
                    f"{c.wall_b_s / 60:.1f} min on MuJoCo ({c.wall_a_s / c.wall_b_s:.2f}×; "
                    "each sweep two jobs at a time).")
    lines = [" ".join(text)]
    if len(c.differ):
        lines += ["", "| γ1 [°] | γ2 [°] | seed | PyBullet | MuJoCo |",
                  "| --- | --- | --- | --- | --- |"]
        for key, r in c.differ.iterrows():
            gx, gy, seed = (float(v) for v in key)  # type: ignore[attr-defined]
            pa = f"fell at {r.t_a:.2f} s" if r.fell_a else "stands"
            pb = f"fell at {r.t_b:.2f} s" if r.fell_b else "stands"
            lines.append(f"| {gx:g} | {gy:g} | {int(seed)} | {pa} | {pb} |")
    return "\n".join(lines)


__all__ = ["SweepComparison", "compare_runs", "compare_sweeps", "runs_markdown", "sweeps_markdown"]
