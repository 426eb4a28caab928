"""One run: build everything from the typed config, run the 1 kHz loop, record.

    plant.sense() -> State -> controller.torques(State, Reference) -> saturate -> plant.apply()

The loop copies one float row per step into a buffer; every ``FLUSH`` steps the
rows go to the :class:`~bipedrl.recording.writer.RunWriter` (metrics.csv and
log.mcap, written by a child process). Whatever ends the run — the end of the
episode, a fall, NaN in the state, Ctrl-C/SIGTERM, an exception — the writer is
closed and ``summary.csv`` is written with the status that says what happened.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from bipedrl.balance.support import SupportDetector
from bipedrl.config import Config
from bipedrl.recording.columns import COL, N_METRICS, PHASES, SUMMARY_COLUMNS, SUPPORTS
from bipedrl.recording.scene import scene_update
from bipedrl.recording.writer import RunWriter
from bipedrl.robot.joints import URDF_JOINTS, from_paper, paper_to_urdf
from bipedrl.robot.params import RobotParams
from bipedrl.sim.plant import InitialState, Plant, matrix_to_quat
from bipedrl.state import Reference, State

log = logging.getLogger("bipedrl")
FLUSH = 250  # steps per batch sent to the writer
FALL_CHECK = 10  # steps between (costlier) ground-contact fall checks


class Diverged(RuntimeError):
    """The state became NaN or infinite."""


def standing_posture(knee_bend: float) -> np.ndarray:
    """q (18,) standing with both knees bent by ``knee_bend`` rad, feet flat, trunk upright."""
    q = np.zeros(len(URDF_JOINTS))
    for side in ("left", "right"):
        q[URDF_JOINTS.index(f"{side}_knee")] = knee_bend
        q[URDF_JOINTS.index(f"{side}_hip_pitch")] = -knee_bend / 2
        q[URDF_JOINTS.index(f"{side}_ankle_pitch")] = -knee_bend / 2
    return q


class StandReference:
    """A constant posture (the ``stand`` gait)."""

    phase = "stand"

    def __init__(self, q0: np.ndarray):
        self.ref = Reference(q0=q0, dq0=np.zeros_like(q0), ddq0=np.zeros_like(q0))
        self.step_length_m = math.nan
        self.step_period_s = math.nan

    def at(self, k: int) -> Reference:
        return self.ref

    def phase_at(self, k: int) -> str:
        return "stand"


@dataclass
class Built:
    cfg: Config
    plant: Plant
    controller: object
    reference: StandReference
    init: InitialState
    sink: float


def build(cfg: Config, out_dir: Path) -> Built:
    """Plant, model, controller and reference for ``cfg``."""
    from bipedrl.control.pd import JointPD
    from bipedrl.model.dynamics import RobotModel

    plant_params = RobotParams()
    model_params = plant_params.scaled(cfg.robot.model_mass_scale, cfg.robot.model_inertia_scale)
    plant = Plant(plant_params, cfg.contact, cfg.terrain, cfg.disturbance, cfg.dt,
                  str(out_dir), seed=cfg.seed)
    model = RobotModel(model_params)
    q0 = standing_posture(cfg.gait.knee_bend)
    reference = StandReference(q0)
    controller = JointPD(cfg.controller, model)
    q_init = q0.copy()
    if cfg.disturbance.dq0_paper:
        dq = np.zeros(18)
        dq[: len(cfg.disturbance.dq0_paper)] = cfg.disturbance.dq0_paper
        q_init = q_init + from_paper(dq, "left")
    # Feet flat on the flat ground: base height from the sole pose at q_init.
    soles = plant.sole_pose_in_base(q_init)
    z = -min(p[2] for p, _ in soles)
    init = InitialState(q=q_init, dq=np.zeros(18), base_pos=np.array([0.0, 0.0, z]),
                        base_quat=np.array([0.0, 0.0, 0.0, 1.0]), base_lin_vel=np.zeros(3),
                        base_ang_vel=np.zeros(3))
    sink = 0.0
    if plant.pad is not None:
        sink = plant.pad.static_deflection(plant.mass * 9.81)
    # Nominal ZMP of the standing posture: the ground projection of the model's COM with
    # the nominal q0 placed as the robot will be (on a slope too: projection along gravity).
    plant.reset(dataclasses.replace(init, q=q0), sink=sink)
    reference.ref.zmp0 = model.com(plant.sense())[:2].copy()
    return Built(cfg, plant, controller, reference, init, sink)


class _Stop(Exception):
    pass


def _sigterm(signum, frame):  # turn SIGTERM into the same path as Ctrl-C
    raise KeyboardInterrupt


def run(cfg: Config, out_dir: str | Path, multirun: bool = False,
        in_process_writer: bool = False) -> dict:
    """Run ``cfg`` into ``out_dir``; returns the summary row (also written to summary.csv)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall0 = time.perf_counter()
    yaml_text = OmegaConf.to_yaml(OmegaConf.structured(cfg))
    built = build(cfg, out)
    plant = built.plant
    names, _, _ = plant.link_frames()
    writer = RunWriter(out, yaml_text, names, scene_update(plant.params,
                                                          matrix_to_quat(plant.R_gw)),
                       write_mcap=cfg.recording.mcap, in_process=in_process_writer)
    old = signal.signal(signal.SIGTERM, _sigterm) if _main_thread() else None
    status, fall_time, rows = "completed", math.nan, np.zeros((0, N_METRICS))
    try:
        for ep in range(cfg.episodes):
            status, fall_time, rows = _episode(built, writer, ep, multirun)
            if status != "completed":
                break
    except KeyboardInterrupt:
        status = "interrupted"
        rows = getattr(writer, "_last_rows", rows)
    except Diverged:
        status = "diverged"
        rows = getattr(writer, "_last_rows", rows)
    except Exception:
        status = "error"
        rows = getattr(writer, "_last_rows", rows)
        raise
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
        writer.close()
        plant.close()
        wall = time.perf_counter() - t_wall0
        built.loop_us = getattr(writer, "loop_us", math.nan)  # type: ignore[attr-defined]
        summary = summarize(cfg, rows, status, fall_time, wall, plant.mass, built)
        pd.DataFrame([summary], columns=SUMMARY_COLUMNS).to_csv(out / "summary.csv",
                                                                index=False)
        log.info("status=%s  sim=%.2fs  wall=%.1fs", status, summary["duration_s"] or 0, wall)
    return summary


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _episode(b: Built, writer: RunWriter, ep: int, multirun: bool):
    cfg, plant, ctrl, ref_src = b.cfg, b.plant, b.controller, b.reference
    n = int(round(cfg.duration / cfg.dt))
    plant.reset(b.init, sink=b.sink)
    support = SupportDetector()
    rows = np.full((n, N_METRICS), np.nan)
    writer._last_rows = rows[:0]  # type: ignore[attr-defined]
    tf_every = max(1, int(round(cfg.recording.tf_period / cfg.dt)))
    tf_t, tf_p, tf_q = [], [], []
    lim = _torque_limits(cfg)
    perm_left, perm_right = paper_to_urdf("left"), paper_to_urdf("right")
    bar = _progress(cfg, n, multirun)
    status, fall_time, flushed = "completed", math.nan, 0
    k = 0
    t_loop = time.perf_counter()
    from bipedrl.balance.polygon import convex_hull, signed_distance
    from bipedrl.balance.zmp import zmp_world

    try:
        for k in range(n):
            s = plant.sense()
            s.support = support.update(s.foot_normal_force())
            ref = ref_src.at(k)
            tau = ctrl.torques(s, ref)
            if not (np.isfinite(tau).all() and np.isfinite(s.q).all()
                    and np.isfinite(s.base_pos).all()):
                writer._last_rows = rows[:k]  # type: ignore[attr-defined]
                raise Diverged(f"non-finite state or torque at t = {s.t:.3f} s")
            tau_sat = np.clip(tau, -lim, lim)
            nsat = int(np.count_nonzero(np.abs(tau) > lim))
            _fill_row(rows[k], s, ref, tau_sat, nsat, ep, ref_src.phase_at(k), cfg, plant,
                      perm_left if s.support != "right" else perm_right,
                      zmp_world, convex_hull, signed_distance)
            for push in cfg.disturbance.pushes:
                if push.start <= s.t < push.start + push.duration:
                    plant.push(push.link, np.array(push.force), np.array(push.point))
            if k % tf_every == 0:
                _, P, Q = plant.link_frames()
                tf_t.append(s.t)
                tf_p.append(P)
                tf_q.append(Q)
            plant.apply(tau_sat)
            plant.step()
            if _fallen(plant, s, cfg, check_contacts=(k % FALL_CHECK == 0)):
                status, fall_time = "fell", s.t
                k += 1
                break
            if (k + 1) % FLUSH == 0:
                writer.rows(rows[flushed:k + 1])
                writer.tf(np.array(tf_t), np.array(tf_p), np.array(tf_q))
                tf_t, tf_p, tf_q = [], [], []
                flushed = k + 1
                writer._last_rows = rows[:flushed]  # type: ignore[attr-defined]
                if bar is not None:
                    bar.update(FLUSH)
        else:
            k = n
    except KeyboardInterrupt:
        writer._last_rows = rows[:k]  # type: ignore[attr-defined]
        _flush_tail(writer, rows, flushed, k, tf_t, tf_p, tf_q)
        raise
    finally:
        if bar is not None:
            bar.close()
        writer.loop_us = 1e6 * (time.perf_counter() - t_loop) / max(k, 1)  # type: ignore[attr-defined]
    _flush_tail(writer, rows, flushed, k, tf_t, tf_p, tf_q)
    return status, fall_time, rows[:k]


def _flush_tail(writer, rows, flushed, k, tf_t, tf_p, tf_q) -> None:
    writer.rows(rows[flushed:k])
    if tf_t:
        writer.tf(np.array(tf_t), np.array(tf_p), np.array(tf_q))


def _torque_limits(cfg: Config) -> np.ndarray:
    leg = np.array([n.startswith(("left_", "right_")) and "shoulder" not in n and "elbow" not in n
                    for n in URDF_JOINTS])
    return np.where(leg, cfg.robot.torque_limit_leg, cfg.robot.torque_limit_upper)


def _fill_row(row, s: State, ref: Reference, tau, nsat, ep, phase, cfg, plant, perm,
              zmp_world, convex_hull, signed_distance) -> None:
    fz = s.foot_normal_force()
    row[COL["t"]] = s.t
    row[COL["episode"]] = ep
    row[COL["phase"]] = PHASES.index(phase)
    row[COL["support"]] = SUPPORTS.index(s.support)
    zmp = zmp_world(s.corner_points, s.sole_forces)
    row[COL["zmp_x"]: COL["zmp_y"] + 1] = zmp
    err = zmp - ref.zmp0
    row[COL["zmp_err_x"]: COL["zmp_err_y"] + 1] = err
    feet = [i for i in range(2) if fz[i] > 1.0]
    margin = math.nan  # no contact: the ZMP and its margin are undefined
    if feet and np.isfinite(zmp).all():
        hull = convex_hull(s.corner_points[feet, :, :2].reshape(-1, 2))
        margin = signed_distance(zmp, hull)
    row[COL["zmp_margin"]] = margin
    row[COL["in_safety_zone"]] = float(margin >= cfg.balance.z1_margin)
    row[COL["com_x"]: COL["com_z"] + 1] = plant.com()
    row[COL["fz_left"]], row[COL["fz_right"]] = fz
    row[COL["F1_left"]: COL["F4_right"] + 1] = s.sole_forces.reshape(-1)
    row[COL["n_saturated"]] = nsat
    e, ed = s.q - ref.q0, s.dq - ref.dq0
    base = COL["dq_1"]
    row[base: base + 54: 3] = e[perm]
    row[base + 1: base + 54: 3] = ed[perm]
    row[base + 2: base + 54: 3] = tau[perm]
    qb = COL[f"q_{URDF_JOINTS[0]}"]
    row[qb: qb + 36: 2] = s.q
    row[qb + 1: qb + 36: 2] = s.dq


def _fallen(plant: Plant, s: State, cfg: Config, check_contacts: bool) -> bool:
    from bipedrl.sim.plant import quat_to_matrix

    z_axis = quat_to_matrix(s.base_quat)[:, 2]
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(z_axis @ plant.R_gw[:, 2])))))
    if tilt > cfg.fall.max_tilt_deg:
        return True
    if plant.ground_height(s.base_pos) < cfg.fall.min_pelvis_height:
        return True
    return bool(check_contacts and cfg.fall.non_foot_contact and plant.non_foot_ground_contact())


def _progress(cfg: Config, n: int, multirun: bool):
    mode = cfg.recording.progress
    show = mode == "on" or (mode == "auto" and not multirun and sys.stderr.isatty()
                            and n * cfg.dt >= 2.0)
    if not show:
        return None
    from tqdm import tqdm

    return tqdm(total=n, unit="step", desc=cfg.name, leave=False)


def summarize(cfg: Config, rows: np.ndarray, status: str, fall_time: float, wall: float,
              mass: float, built: Built | None = None) -> dict:
    """One summary row from the metric rows of the last episode (values that do not apply
    are empty)."""
    nan = math.nan
    out: dict = {c: nan for c in SUMMARY_COLUMNS}
    out.update(experiment=cfg.name, controller=cfg.controller.name, contact=cfg.contact.kind,
               seed=cfg.seed, status=status, robot_mass_kg=round(mass, 6),
               slope_x_deg=cfg.terrain.slope_x_deg, slope_y_deg=cfg.terrain.slope_y_deg,
               episodes=cfg.episodes, fell=status == "fell",
               fall_time_s=fall_time if status == "fell" else nan, wall_time_s=wall)
    if len(rows) == 0:
        out["duration_s"] = 0.0
        return out
    C = COL
    t = rows[:, C["t"]]
    out["duration_s"] = float(t[-1] + cfg.dt)
    ex, ey = rows[:, C["zmp_err_x"]], rows[:, C["zmp_err_y"]]
    ok = np.isfinite(ex) & np.isfinite(ey)
    if ok.any():
        out["zmp_err_rms_x"] = float(np.sqrt(np.mean(ex[ok] ** 2)))
        out["zmp_err_rms_y"] = float(np.sqrt(np.mean(ey[ok] ** 2)))
        out["zmp_err_max"] = float(np.max(np.hypot(ex[ok], ey[ok])))
    out["safety_zone_fraction"] = float(np.mean(rows[:, C["in_safety_zone"]] > 0.5))
    margins = rows[:, C["zmp_margin"]]
    if np.isfinite(margins).any():
        out["min_zmp_margin"] = float(np.nanmin(margins))
    last = rows[-1]
    b = C["dq_1"]
    out["dq_rms_final"] = float(np.sqrt(np.mean(last[b: b + 54: 3] ** 2)))
    out["dqd_rms_final"] = float(np.sqrt(np.mean(last[b + 1: b + 54: 3] ** 2)))
    out["saturated_fraction"] = float(np.mean(rows[:, C["n_saturated"]] > 0))
    last_s = t >= t[-1] - 1.0 + 1e-9
    out["fz_mean_last_s"] = float(np.mean(rows[last_s, C["fz_left"]] + rows[last_s, C["fz_right"]]))
    if built is not None and built.plant.pad is not None:
        out["pad_deflection_mm"] = 1e3 * built.plant.pad.mean_deflection()
    if built is not None:
        out["step_length_m"] = built.reference.step_length_m
        out["step_period_s"] = built.reference.step_period_s
    wall = max(wall, 1e-9)
    out["loop_us_per_step"] = getattr(built, "loop_us", math.nan)
    out["real_time_factor"] = out["duration_s"] / wall
    return out
