"""The output contract: columns of ``metrics.csv`` and ``summary.csv``, with units.

The control loop writes one float row per step into a buffer laid out as
:data:`METRIC_COLUMNS`; the writer turns the coded columns (phase, support) into
words. The README's column table is generated from :data:`METRIC_DOC` and
:data:`SUMMARY_DOC` (``bipedrl.recording.columns.markdown_table``).
"""

from __future__ import annotations

import re

from bipedrl.robot.joints import URDF_JOINTS

PHASES = ("stand", "ssp", "dsp", "flight")
"""Gait phase codes: 0 stand, 1 single support, 2 double support, 3 no contact."""
SUPPORTS = ("double", "left", "right", "none")
"""Support codes as measured from the sole sensors."""

_BASE = [
    ("t", "s", "simulated time"),
    ("episode", "-", "episode number (0-based)"),
    ("phase", "-", "nominal gait phase: stand / ssp / dsp / flight"),
    ("support", "-", "measured support: double / left / right / none"),
    ("zmp_x", "m", "ZMP of the ground reaction (both feet), world x"),
    ("zmp_y", "m", "ZMP, world y"),
    ("zmp_err_x", "m", "ZMP minus nominal ZMP 0_zmp, x"),
    ("zmp_err_y", "m", "ZMP minus nominal ZMP 0_zmp, y"),
    ("zmp_margin", "m",
     "signed distance of the ZMP to the support polygon edge (negative outside)"),
    ("in_safety_zone", "bool", "ZMP inside safety zone Z1 (1) or not (0)"),
    ("com_x", "m", "whole-body centre of mass, world x"),
    ("com_y", "m", "centre of mass, world y"),
    ("com_z", "m", "centre of mass, world z"),
    ("fz_left", "N", "sole-normal force of the left foot (F1+F2+F3+F4)"),
    ("fz_right", "N", "sole-normal force of the right foot"),
]
_SENSORS = [(f"F{k}_{side}", "N", f"sensor F{k} of the {side} sole (Fig. 3a)")
            for side in ("left", "right") for k in range(1, 5)]
_LEARN = [
    ("R", "-", "external reinforcement: 1 when |ZMP error| exceeds the limit (a penalty)"),
    ("R_hat", "-", "internal reinforcement R̂ (TD error, eq. 4/7)"),
    ("v", "-", "critic output v (AEN)"),
    ("sigma", "N·m", "SAM standard deviation σ (eq. 8) times its torque scale"),
    ("n_saturated", "-", "joints at their torque limit this step"),
]
_PAPER = [
    col
    for i in range(1, 19)
    for col in (
        (f"dq_{i}", "rad", f"q − q0 of paper joint {i} (numbering follows the support leg)"),
        (f"dqd_{i}", "rad/s", f"q̇ − q̇0 of paper joint {i}"),
        (f"tau_{i}", "N·m", f"applied torque P of paper joint {i}"),
    )
]
_URDF = [
    col
    for name in URDF_JOINTS
    for col in (
        (f"q_{name}", "rad", f"angle of joint {name} (fixed URDF order)"),
        (f"qd_{name}", "rad/s", f"velocity of joint {name}"),
    )
]

_RAW = [("zmp0_x", "m", "nominal ZMP 0_zmp, world x"), ("zmp0_y", "m", "nominal ZMP, world y")] + [
    (f"base_{c}", "m" if c in "xyz" else "-",
     f"pelvis frame {'position' if c in 'xyz' else 'orientation (quaternion)'} {c}, world")
    for c in ("x", "y", "z", "qx", "qy", "qz", "qw")
] + [
    (f"corner_{ax}_{side}_{k}", "m", f"world {ax} of sole corner {k} of the {side} foot")
    for side in ("left", "right") for k in range(1, 5) for ax in ("x", "y")
]

_WRENCH = [(f"F{ax}_{side}", "N", f"ground reaction force on the {side} foot, world {ax}")
           for side in ("left", "right") for ax in ("x", "y", "z")]
"""The total ground force on each foot in world axes (Fig. 13): the sum of its pad corners'
forces (vertical and horizontal units). Last in the row, so older column indices hold."""

_QREF = [(f"dqref_{i}", "rad", f"q_ref − q0 of paper joint {i}: the modification of the nominal "
           "motion by q_ref (Sect. 4.4; empty without q_ref)") for i in range(1, 19)]

_ZMPD = [("zmpd_x", "m", "the desired ZMP p_d = 0_zmp + k_dcm (ξ − ξ_0) that q_ref asks of the "
           "ground at this step (at the footholds; Sect. 4.4), world x (empty without q_ref)"),
          ("zmpd_y", "m", "the desired ZMP p_d, world y (empty without q_ref)")]
"""What q_ref asks of the ground, so its force-level tracking (ZMP − p_d) is measurable from
any run folder. Last in the row, so older column indices hold."""

_TPLAN = [("t_plan", "s", "the plan's time τ at which the nominal references (and q_ref) are "
            "read this step: t, or the gait clock's where phases go by contact "
            "(controller.stabilizer.clock.on)")]
"""Where the gait clock holds or moves the plan (issue 27). Last in the row, so older column
indices hold."""

METRIC_DOC: list[tuple[str, str, str]] = (_BASE + _SENSORS + _LEARN + _PAPER + _URDF + _RAW
                                          + _WRENCH + _QREF + _ZMPD + _TPLAN)
METRIC_COLUMNS: list[str] = [c for c, _, _ in METRIC_DOC]
COL = {c: i for i, c in enumerate(METRIC_COLUMNS)}
N_METRICS = len(METRIC_COLUMNS)

SUMMARY_DOC: list[tuple[str, str, str]] = [
    ("experiment", "-", "experiment name"),
    ("controller", "-", "controller mix"),
    ("contact", "-", "footpad or rigid"),
    ("seed", "-", "seed"),
    ("status", "-", "completed / fell / interrupted / diverged / error"),
    ("robot_mass_kg", "kg", "plant mass (Table 1 sums to 78.66 kg; plus any payload)"),
    ("slope_x_deg", "deg", "γ1"),
    ("slope_y_deg", "deg", "γ2"),
    ("duration_s", "s", "simulated time reached in the last episode"),
    ("episodes", "-", "episodes run"),
    ("fell", "bool", "the robot fell in the last episode"),
    ("fall_time_s", "s", "time of the fall (empty if none)"),
    ("zmp_err_rms_x", "m", "RMS of zmp_err_x over the last episode"),
    ("zmp_err_rms_y", "m", "RMS of zmp_err_y"),
    ("zmp_err_max", "m", "max |ZMP error| (Euclidean)"),
    ("safety_zone_fraction", "-", "fraction of steps with the ZMP inside Z1"),
    ("min_zmp_margin", "m", "smallest zmp_margin"),
    ("dq_rms_final", "rad", "RMS over the 18 joints of q − q0 at the end"),
    ("dqd_rms_final", "rad/s", "RMS over the 18 joints of q̇ − q̇0 at the end"),
    ("saturated_fraction", "-", "fraction of steps with at least one torque at its limit"),
    ("impact_peak_fz", "N", "largest peak_fz of steps.csv (gait runs; empty: no whole window)"),
    ("impact_zmp_recovery_s", "s",
     "z1_back_s of that step (empty: no peak, or not back in Z1 within the step)"),
    ("fz_mean_last_s", "N", "mean of fz_left + fz_right over the last second"),
    ("pad_deflection_mm", "mm", "mean footpad deflection at the end (footpad runs)"),
    ("step_length_m", "m", "step length of the nominal gait (gait runs)"),
    ("step_period_s", "s", "step period of the nominal gait (gait runs)"),
    ("wall_time_s", "s", "wall-clock time of the run"),
    ("real_time_factor", "-", "simulated time / wall time of the whole run (set-up included)"),
    ("loop_us_per_step", "µs",
     "wall time per control step of the loop alone (from the 3rd step; the time spent "
     "loading or compiling kernels left out)"),
]
SUMMARY_COLUMNS: list[str] = [c for c, _, _ in SUMMARY_DOC]
LEARNING_DOC = [
    ("episode", "-", "episode number (0-based)"),
    ("status", "-", "completed / fell / interrupted / diverged"),
    ("zmp_err_rms", "m", "RMS of the ZMP error over the episode, |(x, y)|"),
    ("zmp_err_rms_x", "m", "RMS of zmp_err_x"),
    ("zmp_err_rms_y", "m", "RMS of zmp_err_y"),
    ("r_fraction", "-", "fraction of steps with the binary R = 1"),
    ("sigma_mean", "N·m", "mean SAM σ"),
    ("r_hat_mean", "-", "mean R̂"),
    ("r_hat_abs_mean", "-", "mean |R̂|"),
    ("v_mean", "-", "mean critic value v"),
    ("p_dr_x_mean", "N·m", "mean P_dr about x (the toy)"),
    ("p_dr_y_mean", "N·m", "mean P_dr about y (the toy)"),
]
"""``learning.csv``: one row per episode where a learner ran."""
LEARNING_COLUMNS = [c for c, _, _ in LEARNING_DOC]

TIMING_COLUMNS = ("wall_time_s", "real_time_factor", "loop_us_per_step")


_FAMILIES = [
    (re.compile(r"^dq_\d+$"), "`dq_<i>`",
     "q − q0 of paper joint i = 1..18 (numbering follows the support leg)"),
    (re.compile(r"^dqd_\d+$"), "`dqd_<i>`", "q̇ − q̇0 of paper joint i"),
    (re.compile(r"^tau_\d+$"), "`tau_<i>`", "applied torque P of paper joint i"),
    (re.compile(r"^dqref_\d+$"), "`dqref_<i>`",
     "q_ref − q0 of paper joint i: the modification of the nominal motion by q_ref (Sect. 4.4; "
     "empty without q_ref); with q_ref, `dq_<i>` and `dqd_<i>` are q − q_ref, q̇ − q̇_ref"),
    (re.compile(r"^q_"), "`q_<joint>`", "angle of a joint by URDF name (fixed order)"),
    (re.compile(r"^qd_"), "`qd_<joint>`", "velocity of a joint by URDF name"),
    (re.compile(r"^base_q"), "`base_qx, base_qy, base_qz, base_qw`",
     "pelvis orientation in the world, quaternion"),
    (re.compile(r"^base_[xyz]$"), "`base_x, base_y, base_z`", "pelvis frame position, world"),
    (re.compile(r"^corner_"), "`corner_<x|y>_<foot>_<k>`",
     "world x / y of sole corner k = 1..4 (the sensor positions) of the left / right foot"),
    (re.compile(r"^F[xyz]_(left|right)$"), "`Fx_<foot>, Fy_<foot>, Fz_<foot>`",
     "ground reaction force on the left / right foot, world x / y / z (all pad units)"),
]


def markdown_table(doc: list[tuple[str, str, str]]) -> str:
    """A README table of columns, units and meanings; per-joint and per-corner families are
    collapsed to one row each."""
    lines = ["| column | unit | meaning |", "| --- | --- | --- |"]
    seen: set[str] = set()
    for col, unit, meaning in doc:
        for pat, name, text in _FAMILIES:
            if pat.match(col):
                if name not in seen:
                    seen.add(name)
                    lines.append(f"| {name.replace('|', chr(92) + '|')} | {unit} | {text} |")
                break
        else:
            lines.append(f"| `{col}` | {unit} | {meaning.replace('|', chr(92) + '|')} |")
    return "\n".join(lines)
