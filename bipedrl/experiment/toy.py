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
episode), ``policy.pt`` when a compensator with state ran. The episodes step through
:mod:`bipedrl.experiment.loop`, the loop every plant uses.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from bipedrl.balance.polygon import convex_hull, signed_distance
from bipedrl.balance.reinforcement import reinforcement
from bipedrl.balance.zmp import zmp_deviation, zmp_world
from bipedrl.config import Config, to_yaml
from bipedrl.control.pd import posture_pd
from bipedrl.experiment.build import make_learner
from bipedrl.experiment.loop import EpisodeEnd, Loop
from bipedrl.recording.columns import (
    COL,
    LEARNING_COLUMNS,
    N_METRICS,
    PHASES,
    SUMMARY_COLUMNS,
    SUPPORTS,
)
from bipedrl.recording.policyfile import write_state_dict
from bipedrl.recording.summary import config_meta, learning_row, summarize
from bipedrl.recording.writer import RunWriter
from bipedrl.robot.params import RobotParams
from bipedrl.sim.toy import G, ToyConfig, ToyPlant, ToySense, upright_posture

log = logging.getLogger("bipedrl")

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


def nominal_forces(toy: ToyConfig, params: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """Flat-ground nominal (F⁰ (4,) N, 0_zmp (2,) m in the sole frame) of the posture q0 = 0.

    Ankle link and pendulum upright above the ankle axes, so the COP is the vertical projection
    of the whole COM: only the foot's own COM, (l2 − l1)/2 forward of the axes, moves it off
    the origin. The four pad units act as equal linear springs under a rigid sole (the
    stiffening is the same at each corner to first order), hence F⁰ = the minimum-norm corner
    forces of that wrench.
    """
    from bipedrl.balance.zmp import corner_forces_from_wrench

    g = params.geometry
    m_foot = params.links["foot"].mass
    m_tot = m_foot + params.links["ankle"].mass + toy.mass
    x_cop = m_foot * (g.l2 - g.l1) / 2 / m_tot
    Fz = m_tot * G
    F0 = corner_forces_from_wrench(Fz, 0.0, -Fz * x_cop, params.sole_sensor_positions())
    return F0, np.array([x_cop, 0.0])




def ankle_torque(q: np.ndarray, dq: np.ndarray, P_dr: np.ndarray, cfg: Config,
                 dq_gyro: np.ndarray | None = None) -> np.ndarray:
    """(2,) ankle torques (roll, pitch), N·m: posture PD (encoder rates ``dq`` with
    ``toy.kd``, and the trunk-gyro rates ``dq_gyro`` with ``toy.kd_trunk`` when given) minus
    P_dr (the sign of the module docstring: a held P_dr changes the ground-reaction moment by
    +P_dr's sign), saturated at ``robot.torque_limit_leg``."""
    tau = posture_pd(q, dq, cfg.toy.kp, cfg.toy.kd) - np.asarray(P_dr, float)
    if dq_gyro is not None:
        tau -= cfg.toy.kd_trunk * np.asarray(dq_gyro, float)
    lim = cfg.robot.torque_limit_leg
    return np.clip(tau, -lim, lim)


def make_compensator(cfg: Config):
    """The compensator of ``cfg.controller.compensator`` (``none`` → None), loaded from
    ``compensator.load`` when that is set; GARIC with the toy's fall guard."""
    r_max = 2.0 if cfg.balance.graded else 1.0  # the largest one-step R
    return make_learner(cfg, p_max=cfg.robot.torque_limit_leg,  # fall guard: P_dr in limits
                        fall_penalty=r_max, td_clip=r_max)


class ToyAgent:
    """The toy's side of the loop: ZMP error, ΔM and R from the sole sensors, the compensator
    (P2, eq. 9: ankle only) behind its low-pass, the posture PD, the metrics row and the trace,
    and the fall check (pendulum tilt)."""

    def __init__(self, cfg: Config, plant: ToyPlant, comp, writer: RunWriter):
        self.cfg, self.plant, self.comp, self.writer = cfg, plant, comp, writer
        g = plant.params.geometry
        self.l123 = (g.l1, g.l2, g.l3)
        self.F0, zmp0_sole = nominal_forces(cfg.toy, plant.params)  # (4,), (2,)
        self.z0_sole = np.array([zmp0_sole[0], zmp0_sole[1], -g.ankle_height])
        self.normal = plant.R_gw[:, 2]
        self.limit = cfg.balance.zmp_error_limit
        self.graded = cfg.balance.graded
        tau_f = cfg.toy.p_dr_filter
        self.a_f = 1.0 - math.exp(-cfg.dt / tau_f) if tau_f > 0 else 1.0
        self.tf_every = max(1, int(round(cfg.recording.tf_period / cfg.dt)))
        self.learn = cfg.controller.compensator.learn  # false: frozen, σ = 0
        self.learns = bool(getattr(comp, "has_critic", False))

    def begin(self, ep: int, n: int, record_tf: bool) -> None:
        self.ep = ep
        self.rows = np.full((n, N_METRICS), np.nan)
        self.trace = np.full((n, len(TRACE_COLUMNS)), np.nan)
        self.record_tf = record_tf
        self.tf_t: list[float] = []
        self.tf_p: list[np.ndarray] = []
        self.tf_q: list[np.ndarray] = []
        self.e = np.zeros(2)  # the AEN's "tracking error" (TRACKING_ERROR)
        self.P = np.zeros(2)  # (2,) P_dr reaching the ankle (after the low-pass), N·m
        self.done = 0

    def control(self, k: int, s: ToySense) -> np.ndarray:
        F = s.sole_forces
        l1, l2, l3 = self.l123
        dMx, dMy, _, _, _ = zmp_deviation(F, self.F0, l1, l2, l3)
        zmp = zmp_world(s.corner_points[None], F[None], self.normal)  # (2,)
        zmp0 = (s.foot_pos + s.foot_rot @ self.z0_sole)[:2]
        err = zmp - zmp0
        R = reinforcement(math.hypot(err[0], err[1]), self.limit, self.graded)
        e = self.e
        e[0], e[1] = abs(err[0]), abs(err[1])
        if self.comp is not None:
            P_cmd = self.comp.step(np.array([dMx, dMy]), e, R, self.learn)
            self.P += self.a_f * (P_cmd - self.P)  # first-order low-pass (P_DR_FILTER), exact
        self.zmp, self.err, self.R = zmp, err, R
        return ankle_torque(s.q, s.dq, self.P, self.cfg, s.dq_gyro)  # eq. 9: τ = −P_dr

    def record(self, k: int, s: ToySense, tau: np.ndarray) -> np.ndarray:
        comp, err, P = self.comp, self.err, self.P
        if self.learns:
            r_hat, v, sigma = comp.R_hat, comp.v, comp.sigma
        else:  # R̂, v, σ empty without a learner (the PI or no compensator)
            r_hat = v = sigma = math.nan
        self.trace[k] = (s.t, self.R, r_hat, v, sigma, err[0], err[1], P[0], P[1])
        R_bin = reinforcement(math.hypot(err[0], err[1]), self.limit)  # the metric: binary
        _fill_row(self.rows[k], s, self.ep, self.zmp, err, R_bin, r_hat, v, sigma, self.plant,
                  self.cfg)
        self.rows[k, COL["n_saturated"]] = float(np.count_nonzero(
            np.abs(tau) >= self.cfg.robot.torque_limit_leg))
        if self.record_tf and k % self.tf_every == 0:
            _, Pf, Qf = self.plant.link_frames()
            self.tf_t.append(s.t)
            self.tf_p.append(Pf)
            self.tf_q.append(Qf)
        return tau

    def fallen(self, k: int, s: ToySense) -> bool:
        tilt = math.acos(max(-1.0, min(1.0, float(_pendulum_axis(s) @ self.normal))))
        return tilt > FALL_TILT or not np.isfinite(s.q).all()

    def flush(self, upto: int) -> None:
        self.done = max(self.done, upto)  # the toy writes its last episode when it ends

    def write(self) -> None:
        """The rows (and /tf) of the episode so far into the writer."""
        if self.done:
            self.writer.rows(self.rows[:self.done])
        if self.record_tf and self.tf_t:
            self.writer.tf(np.array(self.tf_t), np.array(self.tf_p), np.array(self.tf_q))


def run_toy(cfg: Config, out_dir: Path | str, in_process_writer: bool = False,
            clock: Callable[[str], None] | None = None) -> dict:
    """Run ``cfg.episodes`` episodes of the toy into ``out_dir``; returns the summary row."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall0 = time.perf_counter()
    plant = ToyPlant(cfg.toy, cfg.contact, cfg.terrain, cfg.dt)
    comp = make_compensator(cfg)
    yaml_text = to_yaml(cfg)
    writer = RunWriter(out, yaml_text, plant.link_names, None, write_mcap=cfg.recording.mcap,
                       in_process=in_process_writer)
    agent = ToyAgent(cfg, plant, comp, writer)
    loop = Loop(plant, agent, clock)
    learning: list[dict] = []
    status, fall_time = "completed", math.nan
    rows = np.zeros((0, N_METRICS))
    try:
        for ep in range(cfg.episodes):
            last = ep == cfg.episodes - 1
            end = _episode(cfg, plant, agent, loop, ep, last)
            rows, trace = agent.rows[:end.steps], agent.trace[:end.steps]
            fall_time = end.fall_time
            learning.append(_learning_row(ep, end.status, rows, trace))
            if ep % 10 == 9 or last or ep == 0:  # progress (also in bipedrl.log)
                L = learning[-1]
                log.info("toy: episode %d/%d %s  ZMP error RMS %.1f mm  R %.2f  σ %.2f N·m",
                         ep + 1, cfg.episodes, end.status, 1e3 * L["zmp_err_rms"],
                         L["r_fraction"], L["sigma_mean"])
            if ep == 0:
                _trace_csv(trace, out / "episode_first.csv")
            if last:
                agent.write()
                _trace_csv(trace, out / "episode_last.csv")
            status = end.status
    except KeyboardInterrupt:
        status = "interrupted"
        rows = agent.rows[:agent.done]
        agent.write()
    finally:
        writer.close()
        plant.close()
        if comp is not None:
            write_state_dict(out / "policy.pt", comp.state_dict())
        pd.DataFrame(learning, columns=LEARNING_COLUMNS).to_csv(out / "learning.csv", index=False)
        wall = time.perf_counter() - t_wall0
        meta = {**config_meta(cfg, status, wall), "robot_mass_kg": round(plant.mass, 6),
                "fall_time_s": fall_time, "loop_us_per_step": loop.loop_us,
                "pad_deflection_mm": 1e3 * plant.pad.mean_deflection()}
        summary = summarize(rows, meta, cfg.dt)
        pd.DataFrame([summary], columns=SUMMARY_COLUMNS).to_csv(out / "summary.csv", index=False)
        log.info("toy: status=%s episodes=%d wall=%.1fs", status, len(learning), wall)
    return summary


def _episode(cfg: Config, plant: ToyPlant, agent: ToyAgent, loop: Loop, ep: int,
             last: bool) -> EpisodeEnd:
    """One episode from the start pose; the compensator's weights persist across episodes."""
    n = int(round(cfg.duration / cfg.dt))
    plant.reset(upright_posture(plant.R_gw) if cfg.toy.start == "upright" else None)
    if agent.comp is not None:
        agent.comp.reset_episode()
    agent.begin(ep, n, record_tf=last)
    end = loop.episode(n)
    if agent.comp is not None:  # close the last interval; a fall ends the TD chain
        agent.comp.end_episode(agent.e, end.status == "fell", agent.learn)
    return end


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
    return learning_row(ep, status, rows, trace[:, 7:9])


def _trace_csv(trace: np.ndarray, path: Path) -> None:
    pd.DataFrame(trace, columns=TRACE_COLUMNS).to_csv(path, index=False)
