"""Episodes of the toy balance plant with a compensator kept across them (issue 6).

Per control step k (dt = cfg.dt), with S = plant.sense():

    ΔM = (ΔM_x, ΔM_y)      from F1..F4 and the flat-ground nominal F⁰ (Sect. 3.3, zmp_deviation)
    ZMP error  = ZMP(S) − 0_zmp (world x, y; 0_zmp = the flat nominal COP carried by the foot)
    R = 1 if |ZMP error| > balance.zmp_error_limit else 0          (external reinforcement)
    e = (|ZMP err x|, |ZMP err y|), m   the AEN's "tracking error" inputs (TRACKING_ERROR)
    P_dr = compensator.step(ΔM, e, R)                              (GARIC, PI or none)
    τ = −K_p q − K_d q̇  −  P_dr                                    (eq. 9: ankle only)

Sign of P_dr (measured, tests/test_toy.py). P_dr is the requested change of the ground-reaction
moment about x/y through 0_zmp (:mod:`bipedrl.control.compensator.distribute`). On an inverted
pendulum held by a posture PD, an ankle torque moves the ZMP one way at once (the foot is pushed
against the ground) and the OTHER way once the body has leaned (the COM shifts): a torque +τ on
the pendulum about +x gives ΔM_x ≈ +τ for the first few ms and ΔM_x ≈ −τ·mgh/(K_p − mgh)
(≈ −0.2 τ here) in steady state. A slope is a constant disturbance, so what the compensator must
get right is the held (steady) effect: τ = −P_dr makes a held positive P_dr raise M_x (ZMP to
+y) and M_y (ZMP to −x). The fast opposite response remains (a non-minimum-phase plant), which
is why the PI's proportional gain must stay below 1 here.

Outputs in ``out_dir``: ``learning.csv`` (one row per episode), ``episode_first.csv`` and
``episode_last.csv`` (per-step t, R, R̂, v, σ, ZMP error of the first and the last episode),
``metrics.csv`` + ``log.mcap`` of the last episode (:class:`RunWriter`), ``summary.csv`` (last
episode, :func:`bipedrl.experiment.summarize`), ``policy.pt`` when a compensator with state ran.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from omegaconf import OmegaConf

from bipedrl.balance.polygon import convex_hull, signed_distance
from bipedrl.balance.zmp import zmp_deviation, zmp_world
from bipedrl.config import Config
from bipedrl.control.compensator import GaricCompensator, PICompensator
from bipedrl.control.hybrid import has_critic, reinforcement
from bipedrl.experiment import make_learner, summarize
from bipedrl.recording.columns import COL, N_METRICS, PHASES, SUMMARY_COLUMNS, SUPPORTS
from bipedrl.recording.writer import RunWriter
from bipedrl.sim.toy_plant import ToyPlant, nominal_forces, posture_pd, upright_posture

log = logging.getLogger("bipedrl")

LEARNING_COLUMNS = ["episode", "status", "zmp_err_rms", "zmp_err_rms_x", "zmp_err_rms_y",
                    "r_fraction", "sigma_mean", "r_hat_mean", "r_hat_abs_mean", "v_mean",
                    "p_dr_x_mean", "p_dr_y_mean"]
"""learning.csv: per episode; ZMP errors in m, σ and P_dr in N·m, R̂ and v dimensionless."""
TRACE_COLUMNS = ["t", "R", "R_hat", "v", "sigma", "zmp_err_x", "zmp_err_y", "p_dr_x", "p_dr_y"]
"""episode_first.csv / episode_last.csv: per step; s, -, -, -, N·m, m, m, N·m, N·m."""
FALL_TILT = 0.35  # rad: pendulum tilt from the ground normal beyond which the toy has fallen


TRACKING_ERROR = "zmp"
"""What the AEN sees as the tracking error e on the toy: |ZMP error| per axis (x, y) in m, scaled by
``controller.compensator.error_scale`` (≈ balance.zmp_error_limit each). The paper's AEN maps
"position and velocity tracking errors and R"; the balance compensator's task is to track the
nominal ZMP, so its tracking error is the ZMP error. The joint errors of the posture PD (the
earlier input, RMS q and q̇) barely move on the toy (the PD holds them near 0 whatever P_dr
does) and left the critic blind to what the actor changes. The value of a state then rises
with the error, so R̂ = R̄ + γv(x') − v(x) credits an interval that ended with a smaller error
even when the binary R stays 1 throughout. Magnitudes, not signed errors (like the RMS joint
errors before): with a signed input the critic's direct links B make v linear in the error, so
it rated an overshoot past 0 as ever better (measured, graded R: P_dr,y ran to −248 N·m)."""


KD_TRUNK = 200.0
"""N·m·s/rad, default of ``toy.kd_trunk``: the velocity gain of the tracking PD applied to the
joint rates estimated from the trunk gyro (ToySense.dq_gyro). The posture PD's reference is
q0 = 0, q̇0 = 0, so −K_d,trunk·q̇ is its own velocity term, not balance feedback (no ZMP or force
enters it); it only uses a cleaner measurement of q̇ than the joint encoder, whose rate carries
the foot's rocking on the pad and caps the encoder gain at ≈ 12 N·m·s/rad at 1 ms. 200 gives the
pendulum mode (K_p − m g h ≈ 1650 N·m/rad on ≈ 28 kg·m², 1.2 Hz) a damping ratio ≈ 0.45 instead
of ≈ 0.03 (measured settling: see the issue 6 note)."""
P_DR_FILTER = 0.1
"""s, default of ``toy.p_dr_filter``: time constant of a first-order low-pass between the
compensator's commanded P_dr (GARIC's SAM output or the PI's) and the ankle. A step of P_dr
first pushes the foot (ZMP the wrong way, within ≈ 25 ms) and only then leans the body (the held
response); the lag keeps the wrong-way spike of a SAM sample small enough not to lift a sole
edge, and is the same for every compensator. 0 = no filter."""


START = "balance"
"""Default of ``toy.start``, the pose every episode starts from (at rest): ``balance`` = the
posture PD's static balance on the slope (the ZMP error of tracking alone is then constant);
``upright`` = the pendulum along the world vertical, which the flat-ground PD snaps back with a
≈ kp·slope ≈ 100 N·m step (measured: ZMP error 60 mm within 0.1 s, overshoot to 100 mm; the toy
falls sideways at a 2° lateral slope), so it is not the default."""


def loop_setting(cfg: Config, key: str, default: float) -> float:
    """``cfg.toy.<key>`` when the config schema has it, else the documented default above."""
    return float(getattr(cfg.toy, key, default))


def ankle_torque(q: np.ndarray, dq: np.ndarray, P_dr: np.ndarray, cfg: Config,
                 dq_gyro: np.ndarray | None = None) -> np.ndarray:
    """(2,) ankle torques (roll, pitch), N·m: posture PD (encoder rates ``dq`` with
    ``toy.kd``, and the trunk-gyro rates ``dq_gyro`` with ``toy.kd_trunk`` when given) minus
    P_dr (the sign of the module docstring: a held P_dr changes the ground-reaction moment by
    +P_dr's sign), saturated at ``robot.torque_limit_leg``."""
    tau = posture_pd(q, dq, cfg.toy.kp, cfg.toy.kd) - np.asarray(P_dr, float)
    if dq_gyro is not None:
        tau -= loop_setting(cfg, "kd_trunk", KD_TRUNK) * np.asarray(dq_gyro, float)
    lim = cfg.robot.torque_limit_leg
    return np.clip(tau, -lim, lim)


def make_compensator(cfg: Config) -> GaricCompensator | PICompensator | None:
    """The compensator of ``cfg.controller.compensator`` (``none`` → None), loaded from
    ``compensator.load`` when that is set."""
    r_max = 2.0 if cfg.balance.reinforcement == "graded" else 1.0  # hybrid.reinforcement
    return make_learner(cfg, p_max=cfg.robot.torque_limit_leg,  # fall guard: P_dr in limits
                        fall_penalty=r_max, td_clip=r_max)  # r_max: the largest one-step R


class _Toy:
    """Plant, nominal reactions and compensator of one run."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.plant = ToyPlant(cfg.toy, cfg.contact, cfg.terrain, cfg.dt)
        g = self.plant.params.geometry
        self.l123 = (g.l1, g.l2, g.l3)
        self.F0, self.zmp0_sole = nominal_forces(cfg.toy, self.plant.params)  # (4,), (2,)
        self.comp = make_compensator(cfg)


def run_toy(cfg: Config, out_dir: Path | str, in_process_writer: bool = False) -> dict:
    """Run ``cfg.episodes`` episodes of the toy into ``out_dir``; returns the summary row."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall0 = time.perf_counter()
    toy = _Toy(cfg)
    plant = toy.plant
    yaml_text = OmegaConf.to_yaml(OmegaConf.structured(cfg))
    writer = RunWriter(out, yaml_text, plant.link_names, None, write_mcap=cfg.recording.mcap,
                       in_process=in_process_writer)
    learning: list[dict] = []
    status, fall_time = "completed", math.nan
    rows = np.zeros((0, N_METRICS))
    loop_us = math.nan
    try:
        for ep in range(cfg.episodes):
            last = ep == cfg.episodes - 1
            ep_status, fall_time, rows, trace, loop_us = _episode(toy, ep, writer if last else None)
            learning.append(_learning_row(ep, ep_status, rows, trace))
            if ep % 10 == 9 or last or ep == 0:  # progress (also in bipedrl.log)
                L = learning[-1]
                log.info("toy: episode %d/%d %s  ZMP error RMS %.1f mm  R %.2f  σ %.2f N·m",
                         ep + 1, cfg.episodes, ep_status, 1e3 * L["zmp_err_rms"],
                         L["r_fraction"], L["sigma_mean"])
            if ep == 0:
                _trace_csv(trace, out / "episode_first.csv")
            if last:
                _trace_csv(trace, out / "episode_last.csv")
            status = ep_status
    except KeyboardInterrupt as stop:
        status = "interrupted"
        rows = getattr(stop, "rows", rows)
        if len(rows):
            writer.rows(rows)
    finally:
        writer.close()
        plant.close()
        if toy.comp is not None:
            torch.save(toy.comp.state_dict(), out / "policy.pt")
        pd.DataFrame(learning, columns=LEARNING_COLUMNS).to_csv(out / "learning.csv", index=False)
        wall = time.perf_counter() - t_wall0
        summary = summarize(cfg, rows, status, fall_time, wall, plant.mass, None)
        summary["loop_us_per_step"] = loop_us
        summary["pad_deflection_mm"] = 1e3 * plant.pad.mean_deflection()
        pd.DataFrame([summary], columns=SUMMARY_COLUMNS).to_csv(out / "summary.csv", index=False)
        log.info("toy: status=%s episodes=%d wall=%.1fs", status, len(learning), wall)
    return summary


def _episode(toy: _Toy, ep: int, writer: RunWriter | None):
    """One episode; returns (status, fall_time, metric rows (n, N_METRICS), trace, µs/step)."""
    cfg, plant, comp = toy.cfg, toy.plant, toy.comp
    n = int(round(cfg.duration / cfg.dt))
    limit = cfg.balance.zmp_error_limit
    graded = cfg.balance.reinforcement == "graded"
    learn = True
    start = str(getattr(cfg.toy, "start", START))
    plant.reset(upright_posture(plant.R_gw) if start == "upright" else None)
    if comp is not None:
        comp.reset_episode()
    rows = np.full((n, N_METRICS), np.nan)
    trace = np.full((n, len(TRACE_COLUMNS)), np.nan)
    tf_every = max(1, int(round(cfg.recording.tf_period / cfg.dt)))
    tf_t, tf_p, tf_q = [], [], []
    l1, l2, l3 = toy.l123
    z0_sole = np.array([toy.zmp0_sole[0], toy.zmp0_sole[1], -plant.params.geometry.ankle_height])
    normal = plant.R_gw[:, 2]
    status, fall_time, k = "completed", math.nan, 0
    e = np.zeros(2)
    P = np.zeros(2)  # (2,) P_dr reaching the ankle (after the low-pass), N·m
    tau_f = loop_setting(cfg, "p_dr_filter", P_DR_FILTER)
    a_f = 1.0 - math.exp(-cfg.dt / tau_f) if tau_f > 0 else 1.0
    learns, nan = has_critic(comp), math.nan  # issue 15: R̂, v, σ empty without a learner
    t0 = time.perf_counter()
    try:
        for k in range(n):
            s = plant.sense()
            F = s.sole_forces
            dMx, dMy, _, _, _ = zmp_deviation(F, toy.F0, l1, l2, l3)
            zmp = zmp_world(s.corner_points[None], F[None], normal)  # (2,)
            zmp0 = (s.foot_pos + s.foot_rot @ z0_sole)[:2]
            err = zmp - zmp0
            R = reinforcement(math.hypot(err[0], err[1]), limit, graded)
            e[0], e[1] = abs(err[0]), abs(err[1])  # the AEN's "tracking error" (TRACKING_ERROR)
            if comp is not None:
                P_cmd = comp.step(np.array([dMx, dMy]), e, R, learn)
                P += a_f * (P_cmd - P)  # first-order low-pass (P_DR_FILTER), exact step
            tau = ankle_torque(s.q, s.dq, P, cfg, s.dq_gyro)  # eq. 9, ankle only: τ = −P_dr
            plant.apply(tau)
            r_hat, v, sigma = (comp.R_hat, comp.v, comp.sigma) if learns else (nan, nan, nan)
            trace[k] = (s.t, R, r_hat, v, sigma, err[0], err[1], P[0], P[1])
            R_bin = reinforcement(math.hypot(err[0], err[1]), limit)  # the metric: binary
            _fill_row(rows[k], s, ep, zmp, err, R_bin, r_hat, v, sigma, plant, cfg)
            rows[k, COL["n_saturated"]] = float(np.count_nonzero(
                np.abs(tau) >= cfg.robot.torque_limit_leg))
            if writer is not None and k % tf_every == 0:
                _, Pf, Qf = plant.link_frames()
                tf_t.append(s.t)
                tf_p.append(Pf)
                tf_q.append(Qf)
            plant.step()
            tilt = math.acos(max(-1.0, min(1.0, float(_pendulum_axis(s) @ normal))))
            if tilt > FALL_TILT or not np.isfinite(s.q).all():
                status, fall_time = "fell", s.t
                k += 1
                break
        else:
            k = n
        if comp is not None:  # close the last interval; a fall ends the TD chain
            comp.end_episode(e, status == "fell", learn)
    except KeyboardInterrupt as stop:
        stop.rows = rows[:k]  # type: ignore[attr-defined]
        if writer is not None and tf_t:
            writer.tf(np.array(tf_t), np.array(tf_p), np.array(tf_q))
        raise
    loop_us = 1e6 * (time.perf_counter() - t0) / max(k, 1)
    if writer is not None:
        writer.rows(rows[:k])
        if tf_t:
            writer.tf(np.array(tf_t), np.array(tf_p), np.array(tf_q))
    return status, fall_time, rows[:k], trace[:k], loop_us


def _pendulum_axis(s) -> np.ndarray:
    """(3,) world direction of the pendulum (ankle → COM): foot_rot · Rx(q1) Ry(q2) e_z."""
    a, b = float(s.q[0]), float(s.q[1])
    local = np.array([math.sin(b), -math.sin(a) * math.cos(b), math.cos(a) * math.cos(b)])
    return s.foot_rot @ local


def _fill_row(row, s, ep, zmp, err, R, r_hat, v, sigma, plant: ToyPlant, cfg: Config) -> None:
    row[COL["t"]] = s.t
    row[COL["episode"]] = ep
    row[COL["phase"]] = PHASES.index("stand")
    row[COL["support"]] = SUPPORTS.index("left")  # the toy's one foot is logged as the left
    row[COL["zmp_x"]: COL["zmp_y"] + 1] = zmp
    row[COL["zmp_err_x"]: COL["zmp_err_y"] + 1] = err
    margin = math.nan
    if np.isfinite(zmp).all():
        margin = signed_distance(zmp, convex_hull(s.corner_points[:, :2]))
    row[COL["zmp_margin"]] = margin
    row[COL["in_safety_zone"]] = float(margin >= cfg.balance.z1_margin)
    row[COL["com_x"]: COL["com_z"] + 1] = plant.com()
    row[COL["fz_left"]] = float(s.sole_forces.sum())
    row[COL["fz_right"]] = 0.0
    row[COL["F1_left"]: COL["F4_left"] + 1] = s.sole_forces
    row[COL["F1_right"]: COL["F4_right"] + 1] = 0.0
    row[COL["R"]] = R
    row[COL["R_hat"]] = r_hat
    row[COL["v"]] = v
    row[COL["sigma"]] = sigma


def _learning_row(ep: int, status: str, rows: np.ndarray, trace: np.ndarray) -> dict:
    ex, ey = trace[:, 5], trace[:, 6]
    ok = np.isfinite(ex) & np.isfinite(ey)
    rx = float(np.sqrt(np.mean(ex[ok] ** 2))) if ok.any() else math.nan
    ry = float(np.sqrt(np.mean(ey[ok] ** 2))) if ok.any() else math.nan
    return {
        "episode": ep, "status": status, "zmp_err_rms": math.hypot(rx, ry),
        "zmp_err_rms_x": rx, "zmp_err_rms_y": ry,
        "r_fraction": float(np.nanmean(rows[:, COL["R"]])),  # binary R, whatever the learner saw
        "sigma_mean": float(np.mean(trace[:, 4])), "r_hat_mean": float(np.mean(trace[:, 2])),
        "r_hat_abs_mean": float(np.mean(np.abs(trace[:, 2]))),
        "v_mean": float(np.mean(trace[:, 3])), "p_dr_x_mean": float(np.mean(trace[:, 7])),
        "p_dr_y_mean": float(np.mean(trace[:, 8])),
    }


def _trace_csv(trace: np.ndarray, path: Path) -> None:
    pd.DataFrame(trace, columns=TRACE_COLUMNS).to_csv(path, index=False)
