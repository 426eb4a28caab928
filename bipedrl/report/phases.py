"""What the time-series figures mark: measured support shaded, touch-downs (measured and
nominal) as vertical lines, and the safety zone Z1 as bounds on the ZMP error.

The touch-downs are those of :mod:`bipedrl.recording.steps` (the one definition of
summary.csv and steps.csv). Pure drawing helpers on a ``metrics.csv`` DataFrame.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bipedrl.balance.polygon import CONTACT_MIN_N, convex_hull
from bipedrl.recording.steps import nominal_touchdowns, touchdowns

SUPPORT_SHADES = {"double": ("0.80", "double support"), "left": ("#dbe9f6", "single, left"),
                  "right": ("#f6dede", "single, right"), "none": ("#fff2b3", "no contact")}
"""Face colour and legend text of each measured support."""
NOMINAL_SHADES = {"dsp": ("0.85", "nominal double support"), "ssp": (None, "")}


def _runs(values: np.ndarray) -> list[tuple[int, int, str]]:
    """[start, stop) and value of each run of equal values."""
    cuts = np.flatnonzero(values[1:] != values[:-1]) + 1
    edges = np.concatenate([[0], cuts, [len(values)]])
    return [(int(a), int(b), str(values[a])) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def shade_support(ax, m: pd.DataFrame, measured: bool = True, legend: bool = True) -> None:
    """Shade the measured support (``measured``) or the nominal phase of ``m`` behind ``ax``."""
    t = m["t"].to_numpy()
    if len(t) < 2:
        return
    dt = float(np.median(np.diff(t)))
    col, shades = ("support", SUPPORT_SHADES) if measured else ("phase", NOMINAL_SHADES)
    seen: set[str] = set()
    for a, b, v in _runs(m[col].to_numpy().astype(str)):
        colour, text = shades.get(v, (None, ""))
        if colour is None:
            continue
        label = text if legend and v not in seen else "_nolegend_"
        seen.add(v)
        ax.axvspan(t[a], t[b - 1] + dt, color=colour, alpha=0.6, lw=0, label=label, zorder=0)


def mark_touchdowns(ax, m: pd.DataFrame, colour: str = "k", label: str | None = "measured "
                    "touch-down", nominal: bool = True) -> None:
    """Vertical lines at the measured touch-downs (solid, ``colour``) and the nominal ones
    (black dashed) of ``m``."""
    t = m["t"].to_numpy()
    fz = m[["fz_left", "fz_right"]].to_numpy()
    for i, e in enumerate(touchdowns(t, fz)):
        ax.axvline(e.t, color=colour, lw=1.0, alpha=0.9,
                   label=label if (i == 0 and label) else "_nolegend_")
    if nominal:
        ph = m["phase"].to_numpy().astype(str)
        for i, tn in enumerate(nominal_touchdowns(t, ph == "dsp", ph == "ssp")):
            ax.axvline(tn, color="k", ls="--", lw=0.9,
                       label="nominal touch-down" if i == 0 else "_nolegend_")


def _chord(poly: np.ndarray, p: np.ndarray, axis: int) -> tuple[float, float]:
    """(lo, hi) of the convex polygon ``poly`` (m, 2) along the line through ``p`` (2,)
    parallel to ``axis`` (0 = x, 1 = y); nan when the line misses it."""
    o = 1 - axis
    lo, hi = np.inf, -np.inf
    m = len(poly)
    for i in range(m):
        a, b = poly[i], poly[(i + 1) % m]
        if (a[o] - p[o]) * (b[o] - p[o]) > 0 or a[o] == b[o]:
            if a[o] == b[o] == p[o]:
                lo, hi = min(lo, a[axis], b[axis]), max(hi, a[axis], b[axis])
            continue
        s = (p[o] - a[o]) / (b[o] - a[o])
        x = a[axis] + s * (b[axis] - a[axis])
        lo, hi = min(lo, x), max(hi, x)
    return (lo, hi) if lo <= hi else (np.nan, np.nan)


def z1_error_bounds(m: pd.DataFrame, margin: float, axis: str, every: int = 5) -> np.ndarray:
    """(n, 2) the ZMP errors along ``axis`` ('x' or 'y') at which the ZMP leaves the safety
    zone Z1 (the support polygon of the feet with more than CONTACT_MIN_N, shrunk by
    ``margin`` m), on the line through the nominal ZMP 0_zmp; m. Computed every ``every``
    rows and held in between; nan where Z1 is empty or the line misses it."""
    k = 0 if axis == "x" else 1
    z0 = m[["zmp0_x", "zmp0_y"]].to_numpy()
    out = np.full((len(m), 2), np.nan)
    for r, z1 in _z1_polygons(m, margin, every):
        lo, hi = _chord(z1, z0[r], k)
        out[r:r + every] = (lo - z0[r, k], hi - z0[r, k])
    return out


_Z1_CACHE: dict = {}


def _z1_polygons(m: pd.DataFrame, margin: float, every: int) -> list[tuple[int, np.ndarray]]:
    """(row, Z1 polygon) every ``every`` rows of ``m`` where Z1 is not empty; the last frame's
    are kept (Fig. 8, 9, 14 and their axes ask for the same polygons: computed once)."""
    key = (len(m), margin, every)
    if _Z1_CACHE.get("m") is m and _Z1_CACHE.get("key") == key:
        return _Z1_CACHE["polygons"]
    from bipedrl.report.gait_figures import inset_polygon

    n = len(m)
    cx = np.stack([m[f"corner_x_{s}_{i}"].to_numpy() for s in ("left", "right")
                   for i in range(1, 5)], axis=1).reshape(n, 2, 4)
    cy = np.stack([m[f"corner_y_{s}_{i}"].to_numpy() for s in ("left", "right")
                   for i in range(1, 5)], axis=1).reshape(n, 2, 4)
    on = m[["fz_left", "fz_right"]].to_numpy() > CONTACT_MIN_N
    polygons = []
    for r in range(0, n, every):
        if not on[r].any() or not np.isfinite(cx[r][on[r]]).all():
            continue
        pts = np.stack([cx[r][on[r]].ravel(), cy[r][on[r]].ravel()], axis=1)
        z1 = inset_polygon(convex_hull(pts), margin)
        if len(z1):
            polygons.append((r, z1))
    _Z1_CACHE.clear()
    _Z1_CACHE.update(m=m, key=key, polygons=polygons)
    return polygons
