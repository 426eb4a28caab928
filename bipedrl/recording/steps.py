"""The impact measures and ``steps.csv``: one definition, used by summary.csv and the figures.

A **touch-down** is measured, not nominal: the first control step at which a foot's
sole-normal force (F1+F2+F3+F4) exceeds :data:`TOUCH_N` after the foot has been below it for
at least :data:`AIRBORNE_S` (so the pad's rebounds of a few ms are not landings; the first row
of a record is never a touch-down: a foot already on the ground did not land), in a contact
that carries :data:`LOAD_N` before the foot is airborne again (so the readings of noisy
sensors under a foot in the air, ``contact.sensor_noise``, are not landings); its time is
where the force last rose through TOUCH_N before it first reached LOAD_N (noise above
TOUCH_N just before the strike is not the strike).

Per touch-down (one row of ``steps.csv``, in time order):

* ``peak_fz``: the largest sole-normal force of the landing foot over the rows with
  t_td ≤ t < t_td + :data:`IMPACT_WINDOW_S`; empty when the record ends before the window does
  (the force may still be rising: a value cut by the end of the run is not a peak);
* ``t_peak_after_s``: when that peak is reached, after the touch-down;
* ``fz_max_step``: the largest normal force of the landing foot over the whole step (a robot
  that bounces can load the foot harder later in the same contact than at the strike);
* ``t_touchdown_nominal_s``: the nominal touch-down nearest to it (the nominal phase turning
  from single to double support); empty when the record holds none;
* ``step_length_m``: x of the landing sole's centre minus x of the other sole's centre at the
  touch-down (world x, the walking direction; the nominal gait's ``step_length_m`` is this
  separation at heel strike);
* ``zmp_err_rms_ssp``, ``zmp_err_rms_dsp``: RMS of |ZMP − 0_zmp| over the step's rows in
  measured single / double support; the step lasts from its touch-down to the next touch-down
  (or the end of the record);
* ``zmp_err_rms_dsp_pd``: RMS of |ZMP − p_d| over the step's rows in measured double support,
  p_d the desired ZMP q_ref asked of the ground (``zmpd_x``, ``zmpd_y`` of metrics.csv; empty
  without q_ref): how well the ground followed q_ref where the weight moves from foot to foot;
* ``z1_back_s``: time from the touch-down until the ZMP is inside the safety zone Z1 and stays
  there for :data:`Z1_HOLD_S`, within the step (0 when it is inside from the touch-down on);
  empty if it never is.

summary.csv: ``impact_peak_fz`` = the largest ``peak_fz``, ``impact_zmp_recovery_s`` = the
``z1_back_s`` of that step (both empty when no step has a whole window). Pure functions on
arrays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TOUCH_N = 10.0
"""Sole-normal force above which a foot touches the ground, N."""
AIRBORNE_S = 0.005
"""How long a foot must have been below TOUCH_N for its next contact to count as a landing, s
(a few control steps, so a single noisy sample is not a flight; a robot that hops lands again
after flights of 15 ms, measured on flat_halfstep with hybrid, and those are landings)."""
IMPACT_WINDOW_S = 0.03
"""Window after a touch-down in which the landing foot's peak normal force is taken, s: the
strike of the foot on the pad. Measured on ``flat_halfstep`` (seed 0): the strike peaks 15–20 ms
after first contact (tracking 206 N, tracking_impact 176 N, hybrid ≈ 2.1 kN); after ≈ 30 ms the
landing foot takes the weight the body drops onto it (tracking: a second rise to 470 N at
+50 ms), which Fig. 13 shows but which is not the strike itself."""
LOAD_N = 50.0
"""Load a contact must reach, before the foot is next airborne, to count as a landing, N (the
q_ref generators' touch-down threshold). With σ = 5 N of noise on each sensor the sum of a
foot in the air reads 8 N on average (the readings are clipped at 0) and crosses TOUCH_N
every few ms, up to ≈ 35 N: 293 "touch-downs" in a flat walk of 10 steps (measured, seed 0)."""
Z1_HOLD_S = 0.02
"""How long the ZMP must stay inside Z1 to count as back, s."""

STEP_COLUMNS = ["step", "foot", "t_touchdown_nominal_s", "t_touchdown_s", "step_length_m",
                "peak_fz", "t_peak_after_s", "fz_max_step", "zmp_err_rms_ssp", "zmp_err_rms_dsp",
                "z1_back_s", "zmp_err_rms_dsp_pd"]
STEP_DOC: list[tuple[str, str, str]] = [
    ("step", "-", "touch-down number, 1-based, in time order"),
    ("foot", "-", "landing foot: left / right"),
    ("t_touchdown_nominal_s", "s", "nominal touch-down nearest to the measured one (empty: none)"),
    ("t_touchdown_s", "s", f"measured touch-down: sole-normal force above {TOUCH_N:g} N after "
                           f"≥ {1e3 * AIRBORNE_S:g} ms below it, in a contact that reaches "
                           f"{LOAD_N:g} N"),
    ("step_length_m", "m", "x of the landing sole centre minus x of the other sole, at touch-down"),
    ("peak_fz", "N", f"peak sole-normal force of the landing foot within "
                     f"{1e3 * IMPACT_WINDOW_S:g} ms of touch-down (empty: the run ended inside)"),
    ("t_peak_after_s", "s", "time of that peak after the touch-down"),
    ("fz_max_step", "N", "largest sole-normal force of the landing foot in the whole step "
                         "(touch-down to the next one or the end)"),
    ("zmp_err_rms_ssp", "m", "RMS of |ZMP error| in measured single support, this step"),
    ("zmp_err_rms_dsp", "m", "RMS of |ZMP error| in measured double support, this step"),
    ("z1_back_s", "s", f"time after touch-down until the ZMP is in Z1 for {1e3 * Z1_HOLD_S:g} ms "
                       "(0: in Z1 from the touch-down on; empty: not within the step)"),
    ("zmp_err_rms_dsp_pd", "m", "RMS of |ZMP − p_d| in measured double support, this step "
                                "(p_d: zmpd_x, zmpd_y of metrics.csv; empty without q_ref)"),
]
FEET = ("left", "right")


@dataclass(frozen=True)
class Touchdown:
    row: int
    """Index of the first row in contact."""
    foot: int
    """0 left, 1 right."""
    t: float
    """Time of that row, s."""


def touchdowns(t: np.ndarray, fz: np.ndarray) -> list[Touchdown]:
    """Every measured touch-down of ``fz`` (n, 2) sole-normal forces [left, right], N, at
    times ``t`` (n,) s, in time order (see the module docstring)."""
    out: list[Touchdown] = []
    if len(t) < 2:
        return out
    dt = float(np.median(np.diff(t)))
    need = max(1, int(round(AIRBORNE_S / dt)))
    n = len(t)
    for foot in (0, 1):
        f = fz[:, foot]
        on = f > TOUCH_N  # nan (not recorded) counts as off
        rises = np.flatnonzero(on[1:] & ~on[:-1]) + 1
        last_on = np.maximum.accumulate(np.where(on, np.arange(n), -1))
        landings = [int(i) for i in rises if i - 1 - last_on[i - 1] >= need]  # off just before
        # the contact of a landing lasts until the foot is next airborne: the next landing's
        # off run, or the end of the record
        ends = [int(last_on[j - 1]) + 1 for j in landings[1:]] + ([n] if landings else [])
        for i, e in zip(landings, ends, strict=True):
            loaded = np.flatnonzero(f[i:e] >= LOAD_N)
            if len(loaded):  # the touch-down: where the force last rose through TOUCH_N
                below = np.flatnonzero(~on[i:i + loaded[0]])  # before it first carried LOAD_N
                r = i + (int(below[-1]) + 1 if len(below) else 0)
                out.append(Touchdown(r, foot, float(t[r])))
    return sorted(out, key=lambda e: (e.row, e.foot))


def nominal_touchdowns(t: np.ndarray, dsp: np.ndarray, ssp: np.ndarray) -> np.ndarray:
    """Times (m,) s at which the nominal phase turns from single (``ssp`` (n,) bool) to double
    support (``dsp`` (n,) bool)."""
    idx = np.flatnonzero(ssp[:-1] & dsp[1:]) + 1
    return np.asarray(t)[idx]


def _rms(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x ** 2))) if x.size else math.nan


def step_table(t: np.ndarray, fz: np.ndarray, sole_x: np.ndarray, zmp_err: np.ndarray,
               in_z1: np.ndarray, single: np.ndarray, double: np.ndarray,
               nominal_td: np.ndarray, zmp_err_pd: np.ndarray | None = None) -> list[dict]:
    """The rows of ``steps.csv`` (dicts keyed by :data:`STEP_COLUMNS`).

    ``t`` (n,) s; ``fz`` (n, 2) N; ``sole_x`` (n, 2) world x of each sole's centre, m;
    ``zmp_err`` (n, 2) m; ``in_z1`` (n,) bool; ``single``, ``double`` (n,) bool measured
    support; ``nominal_td`` (m,) nominal touch-down times, s; ``zmp_err_pd`` (n, 2) ZMP − p_d,
    m (nan where no q_ref ran; None: all nan)."""
    events = touchdowns(t, fz)
    n = len(t)
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    w = max(1, int(round(IMPACT_WINDOW_S / dt))) if dt else 1
    hold = max(1, int(round(Z1_HOLD_S / dt))) if dt else 1
    err = np.hypot(zmp_err[:, 0], zmp_err[:, 1])
    err_pd = (np.full(n, math.nan) if zmp_err_pd is None
              else np.hypot(zmp_err_pd[:, 0], zmp_err_pd[:, 1]))
    out = []
    for s, e in enumerate(events):
        i, f = e.row, e.foot
        end = events[s + 1].row if s + 1 < len(events) else n
        peak = t_peak = math.nan
        if i + w <= n:  # the whole window was recorded
            k = i + int(np.nanargmax(fz[i:i + w, f]))
            peak, t_peak = float(fz[k, f]), float(t[k] - t[i])
        nominal = math.nan
        if len(nominal_td):
            nominal = float(nominal_td[np.argmin(np.abs(nominal_td - e.t))])
        back = math.nan
        inside = np.asarray(in_z1[i:end], bool)
        for j in np.flatnonzero(inside):
            if j + hold <= len(inside) and inside[j:j + hold].all():
                back = float(t[i + j] - t[i])
                break
        end = max(end, i + 1)  # two feet landing at the same step (after a flight): one row
        span = slice(i, end)
        out.append({
            "step": s + 1, "foot": FEET[f], "t_touchdown_nominal_s": nominal,
            "t_touchdown_s": e.t, "step_length_m": float(sole_x[i, f] - sole_x[i, 1 - f]),
            "peak_fz": peak, "t_peak_after_s": t_peak,
            "fz_max_step": float(np.nanmax(fz[span, f])),
            "zmp_err_rms_ssp": _rms(err[span][single[span]]),
            "zmp_err_rms_dsp": _rms(err[span][double[span]]),
            "z1_back_s": back,
            "zmp_err_rms_dsp_pd": _rms(err_pd[span][double[span]]),
        })
    return out


def impact_summary(steps: list[dict]) -> tuple[float, float]:
    """(impact_peak_fz N, impact_zmp_recovery_s s) of summary.csv: the largest ``peak_fz`` of
    the steps and the ``z1_back_s`` of that same step (the impact the peak measures); nan
    where no step has a whole window (and a recovery nan when the ZMP was not back in Z1
    within that step)."""
    best = [s for s in steps if math.isfinite(s["peak_fz"])]
    if not best:
        return math.nan, math.nan
    top = max(best, key=lambda s: s["peak_fz"])
    return float(top["peak_fz"]), float(top["z1_back_s"])


# ------------------------------------------------------------------ adapters
def _from_columns(get, phase_is, support_is, has) -> list[dict]:
    t = np.asarray(get("t"), float)
    fz = np.stack([get("fz_left"), get("fz_right")], axis=1).astype(float)
    sole_x = np.stack([np.mean([get(f"corner_x_{s}_{k}") for k in range(1, 5)], axis=0)
                       for s in FEET], axis=1).astype(float)
    zmp_err = np.stack([get("zmp_err_x"), get("zmp_err_y")], axis=1).astype(float)
    in_z1 = np.asarray(get("in_safety_zone"), float) > 0.5
    single = support_is("left") | support_is("right")
    double = support_is("double")
    nominal = nominal_touchdowns(t, phase_is("dsp"), phase_is("ssp"))
    err_pd = None  # ZMP − p_d (a record from before zmpd_x, zmpd_y: none)
    if has("zmpd_x"):
        err_pd = (np.stack([get("zmp_x"), get("zmp_y")], axis=1).astype(float)
                  - np.stack([get("zmpd_x"), get("zmpd_y")], axis=1).astype(float))
    return step_table(t, fz, sole_x, zmp_err, in_z1, single, double, nominal, err_pd)


def steps_from_rows(rows: np.ndarray) -> list[dict]:
    """:func:`step_table` of metric rows (n, N_METRICS) with the balance columns filled
    (phase and support as codes)."""
    from bipedrl.recording.columns import COL, PHASES, SUPPORTS

    def get(c: str) -> np.ndarray:
        return rows[:, COL[c]]

    return _from_columns(get, lambda p: rows[:, COL["phase"]] == PHASES.index(p),
                         lambda s: rows[:, COL["support"]] == SUPPORTS.index(s),
                         lambda c: c in COL)


def steps_from_columns(cols: dict[str, np.ndarray]) -> list[dict]:
    """:func:`step_table` of the metric columns ``cols`` (name -> (n,) array: every column of
    :data:`bipedrl.recording.summary.STEP_INPUTS`, phase and support as codes)."""
    from bipedrl.recording.columns import PHASES, SUPPORTS

    return _from_columns(lambda c: cols[c], lambda p: cols["phase"] == PHASES.index(p),
                         lambda s: cols["support"] == SUPPORTS.index(s), lambda c: c in cols)


def steps_from_frame(m) -> list[dict]:
    """:func:`step_table` of a ``metrics.csv`` DataFrame (phase and support as words)."""
    return _from_columns(lambda c: m[c].to_numpy(), lambda p: (m["phase"] == p).to_numpy(),
                         lambda s: (m["support"] == s).to_numpy(), lambda c: c in m)


def is_gait(phase_codes_or_words) -> bool:
    """Whether a record has a gait (any phase other than ``stand``)."""
    from bipedrl.recording.columns import PHASES

    p = np.asarray(phase_codes_or_words)
    if p.dtype.kind in "fiu":
        return bool(np.any(p[np.isfinite(p)] != PHASES.index("stand")))
    return bool(np.any(p != "stand"))
