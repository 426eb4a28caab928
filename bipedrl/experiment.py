"""One run: build everything from the typed config, run the 1 kHz loop, record.

    plant.sense() -> State -> controller.torques(State, Reference) -> saturate -> plant.apply()

The loop copies one float row per step into a buffer; every ``FLUSH`` steps the
rows go to the :class:`~bipedrl.recording.writer.RunWriter` (metrics.csv and
log.mcap, written by a child process). Whatever ends the run — the end of the
episode, a fall, NaN in the state, Ctrl-C/SIGTERM, an exception — the writer is
closed and ``summary.csv`` is written with the status that says what happened.
"""

from __future__ import annotations

import contextlib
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
from bipedrl.control.hybrid import HybridController
from bipedrl.gait.reference import GaitReference
from bipedrl.jit import kernel
from bipedrl.recording.columns import COL, N_METRICS, PHASES, SUPPORTS
from bipedrl.recording.scene import scene_update
from bipedrl.recording.summary import config_meta, write_setup_summary
from bipedrl.recording.writer import RunWriter
from bipedrl.robot.joints import URDF_JOINTS, from_paper, paper_to_urdf
from bipedrl.robot.params import RobotParams
from bipedrl.sim.plant import InitialState, Plant, matrix_to_quat, quat_to_matrix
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


def _centred(plant: Plant, q: np.ndarray, iterations: int = 4) -> np.ndarray:
    """``q`` with the legs leaned forward at the ankles (the hips compensate, the trunk stays
    upright) so that the COM stands above the centre of the soles. Standing with the COM
    44 mm behind the sole centre (over the ankles) loads the heel pads more, tilts the robot
    back by ≈ 2 mrad and moves the static ZMP 2.4 mm from where rigid feet would have it."""
    target = (plant.corners_foot[:, 0].max() + plant.corners_foot[:, 0].min()) / 2  # x, foot
    ia = [URDF_JOINTS.index(f"{s}_ankle_pitch") for s in ("left", "right")]
    ih = [URDF_JOINTS.index(f"{s}_hip_pitch") for s in ("left", "right")]

    def offset(lean: float) -> float:
        qq = q.copy()
        qq[ia] += lean
        qq[ih] -= lean
        (p_sole, _), _ = plant.sole_pose_in_base(qq)
        plant._read_links()
        return float(plant.com()[0] - p_sole[0] - target)

    lean, h = 0.0, 1e-4
    for _ in range(iterations):
        e = offset(lean)
        lean -= e * h / (offset(lean + h) - e)
    out = q.copy()
    out[ia] += lean
    out[ih] -= lean
    return out


class StandReference:
    """A constant posture (the ``stand`` gait)."""

    phase = "stand"

    def __init__(self, q0: np.ndarray):
        self.ref = Reference(q0=q0, dq0=np.zeros_like(q0), ddq0=np.zeros_like(q0))
        self.step_length_m = math.nan
        self.step_period_s = math.nan
        self.duration = math.nan

    def at(self, k: int) -> Reference:
        return self.ref

    def phase_at(self, k: int) -> str:
        return "stand"


@dataclass
class Built:
    cfg: Config
    plant: Plant
    controller: HybridController
    reference: StandReference | GaitReference
    init: InitialState
    sink: float


def build(cfg: Config, out_dir: Path) -> Built:
    """Plant, model, controller and reference for ``cfg``."""
    from bipedrl.model.dynamics import RobotModel

    plant_params = RobotParams()
    model_params = plant_params.scaled(cfg.robot.model_mass_scale, cfg.robot.model_inertia_scale)
    plant = Plant(plant_params, cfg.contact, cfg.terrain, cfg.disturbance, cfg.dt,
                  str(out_dir), seed=cfg.seed)
    model = RobotModel(model_params)
    dq_paper = np.zeros(18)
    dq_paper[: len(cfg.disturbance.dq0_paper)] = cfg.disturbance.dq0_paper
    dq_paper *= cfg.disturbance.dq0_sign
    reference: StandReference | GaitReference
    if cfg.gait.kind == "stand":
        q0 = _centred(plant, standing_posture(cfg.gait.knee_bend))
        reference = StandReference(q0)
        soles = plant.sole_pose_in_base(q0)
        nominal = InitialState(q=q0, dq=np.zeros(18),
                               base_pos=np.array([0.0, 0.0, -min(p[2] for p, _ in soles)]),
                               base_quat=np.array([0.0, 0.0, 0.0, 1.0]),
                               base_lin_vel=np.zeros(3), base_ang_vel=np.zeros(3))
        support0 = "left"
    else:
        from bipedrl.gait.cache import plan_cached

        gait = plan_cached(plant_params, dataclasses.replace(cfg.gait, dt=cfg.dt))
        support0 = str(gait.support[0])
        nominal = InitialState(q=gait.q0[0], dq=gait.dq0[0], base_pos=gait.base_pos[0],
                               base_quat=gait.base_quat[0], base_lin_vel=gait.base_lin_vel[0],
                               base_ang_vel=gait.base_ang_vel[0])
        pivot = _support_sole(gait, support0)
        reference = GaitReference(gait, plant.R_gw, pivot)
    paper_side = support0 if support0 in ("left", "right") else "left"
    init = _anchored(plant, nominal, nominal.q + from_paper(dq_paper, paper_side),  # type: ignore[arg-type]
                     paper_side)
    pivot = _sole_world(plant, nominal, paper_side)
    target = None if isinstance(reference, StandReference) else reference.gait.sole_forces0[0]
    sink, tilt = plant.preload(init, pivot, target)
    b = Built(cfg, plant, make_controller(cfg, model, getattr(reference, "gait", None)),
              reference, init, sink)
    b.pivot = pivot  # type: ignore[attr-defined]
    b.tilt = tilt  # type: ignore[attr-defined]
    b.paper_side = paper_side  # type: ignore[attr-defined]
    if isinstance(reference, StandReference):
        # Nominal ZMP of the standing posture: the ground projection of the model's COM with
        # the nominal q0 placed as the robot will be (on a slope: projection along gravity).
        plant.reset(nominal, pivot=pivot, sink=b.sink, tilt=tilt)
        reference.ref.zmp0 = model.com(plant.sense())[:2].copy()
    return b


def _support_sole(gait, support: str) -> np.ndarray:
    if support == "double":
        return gait.foot_pos[0].mean(axis=0)
    return gait.foot_pos[0, 0 if support == "left" else 1]


def _sole_world(plant: Plant, init: InitialState, side: str) -> np.ndarray:
    """World position of the sole origin of ``side`` for ``init`` on flat ground."""
    p_s, _ = plant.sole_pose_in_base(init.q)[0 if side == "left" else 1]
    return init.base_pos + quat_to_matrix(init.base_quat) @ p_s


def _anchored(plant: Plant, nominal: InitialState, q: np.ndarray, side: str) -> InitialState:
    """``nominal`` with joint angles ``q``, the base moved so that the ``side`` sole keeps its
    nominal pose (an initial joint deviation Δq tilts the body, not the support foot)."""
    i = 0 if side == "left" else 1
    p0, R0 = plant.sole_pose_in_base(nominal.q)[i]
    p1, R1 = plant.sole_pose_in_base(q)[i]
    Rb0 = quat_to_matrix(nominal.base_quat)
    Rw = Rb0 @ R0  # world orientation of the sole (flat)
    pw = nominal.base_pos + Rb0 @ p0
    Rb = Rw @ R1.T
    return dataclasses.replace(nominal, q=q, base_pos=pw - Rb @ p1, base_quat=matrix_to_quat(Rb))


def make_controller(cfg: Config, model, gait=None) -> HybridController:
    """The mix of Fig. 4 named by ``cfg.controller`` (``gait``: the nominal gait, for q_ref)."""
    from bipedrl.control.hybrid import Compensator

    c = cfg.controller
    P1: object
    if c.tracking == "pd":
        from bipedrl.control.pd import JointPD

        P1 = JointPD(c, model)
    else:
        from bipedrl.control.gains import joint_gains
        from bipedrl.control.tracking import ComputedTorque

        P1 = ComputedTorque(model, *joint_gains(c.gains), update_model=not c.qref)
    P2 = None
    k = c.compensator
    if k.kind != "none":
        learner = make_learner(cfg)
        P2 = Compensator(learner, k.distribution, cfg.balance.zmp_error_limit,
                         cfg.balance.reinforcement == "graded")
    P3 = None
    if c.impact:
        from bipedrl.control.impact import ImpactController, impact_gains
        from bipedrl.robot.urdf import foot_sole_offset

        g = c.p3
        gains = impact_gains(g.omega_n, g.zeta, g.axes, g.window, g.f_max, g.m_max, g.fade)
        P3 = ImpactController(model, gains, cfg.dt, foot_sole_offset(model.params))
    # --- issue 11: q_ref (Sect. 4.4) and double support at the force level
    qref = split = None
    if c.qref:
        from bipedrl.control.qref import Plan, QRefGenerator

        if gait is None:
            raise ValueError("controller.qref=true needs a gait (not gait=stand)")
        qref = QRefGenerator(model, Plan.from_gait(gait), c.balancing, cfg.dt)
    if c.force_split:
        from bipedrl.control.double_support import ForceSplit

        split = ForceSplit(model, c.split, cfg.dt)
    if P2 is not None and (qref is not None or split is not None):
        from bipedrl.control.p2_gate import GatedCompensator

        P2 = GatedCompensator(P2, qref, cfg.dt, c.split.p2_fade if split is not None else 0.03)
    return HybridController(P1, P2, P3, qref, split)  # type: ignore[arg-type]


def make_learner(cfg: Config, **garic_extra):
    """The compensator's learner for ``cfg.controller.compensator`` (PI or GARIC; ``None``
    for ``none``), resumed from ``compensator.load`` when set. ``garic_extra``: GARIC settings
    a plant adds (the toy's fall guard)."""
    from bipedrl.control.compensator import GaricCompensator, PICompensator

    k = cfg.controller.compensator
    if k.kind == "none":
        return None
    learner: PICompensator | GaricCompensator
    if k.kind == "pi":
        learner = PICompensator(k.pi_config(cfg.dt))
    else:
        learner = GaricCompensator(k.garic_config(cfg.seed, **garic_extra))
    if k.load:
        import torch

        learner.load_state_dict(torch.load(k.load, weights_only=False))
    return learner


def _sigterm(signum, frame):  # turn SIGTERM into the same path as Ctrl-C
    raise KeyboardInterrupt


@dataclass
class EpisodeEnd:
    status: str
    fall_time: float
    steps: int
    loop_us: float


def run(cfg: Config, out_dir: str | Path, multirun: bool = False,
        in_process_writer: bool = False) -> dict:
    """Run ``cfg`` into ``out_dir``; returns the summary row (also written to summary.csv)."""
    if cfg.plant == "toy":
        from bipedrl.toy.run import run_toy

        return run_toy(cfg, Path(out_dir))
    if cfg.plant == "none":
        from bipedrl.gait.record import run_nominal

        return run_nominal(cfg, Path(out_dir))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall0 = time.perf_counter()
    yaml_text = OmegaConf.to_yaml(OmegaConf.structured(cfg))
    try:
        built = build(cfg, out)
    except BaseException as e:  # interrupted (or failed) while setting up: still a summary
        status = "interrupted" if interrupt_inside(e) else "error"
        write_setup_summary(cfg, out, status, time.perf_counter() - t_wall0)
        if status == "interrupted":
            return pd.read_csv(out / "summary.csv").iloc[0].to_dict()
        raise
    plant = built.plant
    writer = RunWriter(out, yaml_text, plant.link_names,
                       scene_update(plant.params, matrix_to_quat(plant.R_gw)),
                       write_mcap=cfg.recording.mcap, in_process=in_process_writer,
                       z1_margin=cfg.balance.z1_margin, dt=cfg.dt,
                       zmp_error_limit=cfg.balance.zmp_error_limit,
                       body_urdf=plant.urdf_path,
                       tf_every=max(1, int(round(cfg.recording.tf_period / cfg.dt))))
    old = signal.signal(signal.SIGTERM, _sigterm) if _main_thread() else None
    end = EpisodeEnd("completed", math.nan, 0, math.nan)
    try:
        for ep in range(cfg.episodes):
            end = _episode(built, writer, ep, multirun)
            if end.status != "completed":
                break
    except KeyboardInterrupt:
        end.status = "interrupted"
    except Diverged:
        end.status = "diverged"
    except BaseException as e:
        if not interrupt_inside(e):
            end.status = "error"
            raise
        end.status = "interrupted"
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
        if not math.isfinite(end.loop_us):  # cut short: the loop time of what ran
            end.loop_us = getattr(built, "loop_us", math.nan)
        meta = _meta(cfg, built, end, time.perf_counter() - t_wall0)
        writer.close(meta)
        plant.close()
        log.info("status=%s  wall=%.1fs  loop=%.0f µs/step", end.status,
                 meta["wall_time_s"], end.loop_us)
    return pd.read_csv(out / "summary.csv").iloc[0].to_dict()


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM until the block is done (POSIX; elsewhere a no-op): a batch
    handed to the writer and the count of rows sent must change together, or an interrupt
    between the two sends the batch twice."""
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:
        yield
        return
    old = mask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, old)


def interrupt_inside(e: BaseException) -> bool:
    """True when ``e`` is, or was caused by, a KeyboardInterrupt (Ctrl-C, or SIGTERM turned
    into one). A Ctrl-C that lands inside a Python callback of a compiled kernel's dispatcher
    (Numba boxes returned arrays through one) surfaces as a SystemError whose cause is the
    KeyboardInterrupt."""
    seen: set[int] = set()
    x: BaseException | None = e
    while x is not None and id(x) not in seen:
        if isinstance(x, KeyboardInterrupt):
            return True
        seen.add(id(x))
        x = x.__cause__ or x.__context__
    return False


def _meta(cfg: Config, b: Built, end: EpisodeEnd, wall: float) -> dict:
    pad = b.plant.pad
    return {
        **config_meta(cfg, end.status, wall), "robot_mass_kg": round(b.plant.mass, 6),
        "fall_time_s": end.fall_time,
        "pad_deflection_mm": 1e3 * pad.mean_deflection() if pad is not None else math.nan,
        "step_length_m": b.reference.step_length_m, "step_period_s": b.reference.step_period_s,
        "loop_us_per_step": end.loop_us,
    }


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _episode(b: Built, writer: RunWriter, ep: int, multirun: bool) -> EpisodeEnd:
    """One episode of the 1 kHz loop; rows go to the writer every FLUSH steps."""
    cfg, plant, ctrl, ref_src = b.cfg, b.plant, b.controller, b.reference
    n = int(round((cfg.duration or ref_src.duration) / cfg.dt))
    plant.reset(b.init, pivot=b.pivot, sink=b.sink, tilt=b.tilt)  # type: ignore[attr-defined]
    ctrl.reset_episode()
    support = SupportDetector()
    rows = np.full((n, N_METRICS), np.nan)
    lim = _torque_limits(cfg)
    perms = {"left": paper_to_urdf("left"), "right": paper_to_urdf("right")}
    pushes = [(p.start, p.start + p.duration, p.link, np.array(p.force), np.array(p.point))
              for p in cfg.disturbance.pushes]
    bar = _progress(cfg, n, multirun)
    end = EpisodeEnd("completed", math.nan, n, math.nan)
    flushed = k = 0
    side = b.paper_side  # type: ignore[attr-defined]
    cos_max_tilt = math.cos(math.radians(cfg.fall.max_tilt_deg))
    t_loop = time.perf_counter()
    try:
        for k in range(n):
            s = plant.sense()
            s.support = support.update(s.foot_normal_force())
            ref = ref_src.at(k)
            tau = ctrl.torques(s, ref)
            ref0, ref = ref, ctrl.ref or ref  # q_ref where the controller made one
            if s.support in ("left", "right"):
                side = s.support  # the paper's numbering follows the support leg
            tau_sat, finite = _record_step(
                rows[k], s.t, ep, PHASES.index(ref_src.phase_at(k)), SUPPORTS.index(s.support),
                s.base_pos, s.base_quat, s.sole_forces, ctrl.signals(), tau, lim, s.q, s.dq,
                ref.q0, ref.dq0, perms[side], ref.zmp0, s.corner_points)
            if ref is not ref0:  # dq_<i> = q − q_ref; the modification q_ref − q0 beside it
                rows[k, _QMOD:_QMOD + 18] = (ref.q0 - ref0.q0)[perms[side]]
            if not finite:
                raise Diverged(f"non-finite state or torque at t = {s.t:.3f} s")
            for t0, t1, link, force, point in pushes:
                if t0 <= s.t < t1:
                    plant.push(link, force, point)
            plant.apply(tau_sat)
            plant.step()
            if _fallen(plant, s, cfg, (k % FALL_CHECK == 0), cos_max_tilt):
                end = EpisodeEnd("fell", s.t, k + 1, math.nan)
                break
            if k == 0:  # the loop clock starts after the first step, which compiles the
                t_loop = time.perf_counter()  # kernels on a cold cache (about 2 s, once)
            if (k + 1) % FLUSH == 0:
                with signals_deferred():  # a Ctrl-C here would send the batch twice (seen)
                    writer.rows(rows[flushed:k + 1])
                    flushed = k + 1
                if bar is not None:
                    bar.update(FLUSH)
    except (KeyboardInterrupt, Diverged):
        writer.rows(rows[flushed:k])  # the step that was cut is not recorded
        raise
    except BaseException as e:
        if not interrupt_inside(e):
            raise
        writer.rows(rows[flushed:k])
        raise KeyboardInterrupt from e
    finally:
        if bar is not None:
            bar.close()
        # µs per step from the 2nd step on, also when the episode was cut (k steps done)
        steps = end.steps if end.status == "fell" or k == n - 1 else k
        b.loop_us = 1e6 * (time.perf_counter() - t_loop) / max(steps - 1, 1)  # type: ignore[attr-defined]
    end.loop_us = b.loop_us  # type: ignore[attr-defined]
    writer.rows(rows[flushed:end.steps])  # COM and /tf: the writer derives them
    return end


def _torque_limits(cfg: Config) -> np.ndarray:
    leg = np.array([n.startswith(("left_", "right_")) and "shoulder" not in n and "elbow" not in n
                    for n in URDF_JOINTS])
    return np.where(leg, cfg.robot.torque_limit_leg, cfg.robot.torque_limit_upper)


_BASE_T, _F0, _C0 = COL["t"], COL["F1_left"], COL["corner_x_left_1"]
_DQ, _Q, _B = COL["dq_1"], COL[f"q_{URDF_JOINTS[0]}"], COL["base_x"]
_QMOD = COL["dqref_1"]


def _fill_row(row: np.ndarray, s: State, ref: Reference, tau: np.ndarray, nsat: int, ep: int,
              phase: str, plant: Plant, perm: np.ndarray, signals: tuple) -> None:
    """Raw values of one step; the balance columns are derived per batch by the writer.
    The numpy form of :func:`_record_step` (which the loop calls; a test checks they agree).
    ``signals`` = (R̂, v, σ)."""
    row[_BASE_T] = s.t
    row[COL["episode"]] = ep
    row[COL["phase"]] = PHASES.index(phase)
    row[COL["support"]] = SUPPORTS.index(s.support)
    row[_B: _B + 3] = s.base_pos  # the writer derives the COM and /tf from pose + joints
    row[_B + 3: _B + 7] = s.base_quat
    fz = s.sole_forces.sum(axis=1)
    row[COL["fz_left"]] = fz[0]
    row[COL["fz_right"]] = fz[1]
    row[_F0: _F0 + 8] = s.sole_forces.ravel()
    row[COL["n_saturated"]] = nsat
    row[COL["R_hat"]: COL["sigma"] + 1] = signals
    e, ed = s.q - ref.q0, s.dq - ref.dq0
    row[_DQ: _DQ + 54: 3] = e[perm]
    row[_DQ + 1: _DQ + 54: 3] = ed[perm]
    row[_DQ + 2: _DQ + 54: 3] = tau[perm]
    row[_Q: _Q + 36: 2] = s.q
    row[_Q + 1: _Q + 36: 2] = s.dq
    row[COL["zmp0_x"]: COL["zmp0_y"] + 1] = ref.zmp0
    row[_C0: _C0 + 16] = s.corner_points[:, :, :2].ravel()


_EP, _PH, _SU, _FZL, _FZR = COL["episode"], COL["phase"], COL["support"], COL["fz_left"], \
    COL["fz_right"]
_NSAT, _RH, _Z0 = COL["n_saturated"], COL["R_hat"], COL["zmp0_x"]
assert COL["fz_right"] == _FZL + 1 and COL["sigma"] == _RH + 2 and COL["zmp0_y"] == _Z0 + 1


@kernel
def _record_step(row, t, ep, phase, support, base_pos, base_quat, sole_forces, signals, tau,
                 lim, q, dq, q0, dq0, perm, zmp0, corners):  # pragma: no cover - compiled
    """Saturate the torques to ±lim, fill ``row`` as :func:`_fill_row` does (with the
    saturated torques) and return (τ_sat (18,), every τ and q finite)."""
    n = tau.shape[0]
    tau_sat = np.empty(n)
    nsat = 0
    finite = True
    for i in range(n):
        x = tau[i]
        if not (math.isfinite(x) and math.isfinite(q[i])):
            finite = False
        y = min(max(x, -lim[i]), lim[i])
        if y != x:
            nsat += 1
        tau_sat[i] = y
    row[_BASE_T] = t
    row[_EP] = ep
    row[_PH] = phase
    row[_SU] = support
    for i in range(3):
        row[_B + i] = base_pos[i]
    for i in range(4):
        row[_B + 3 + i] = base_quat[i]
    for s in range(2):
        fz = 0.0
        for c in range(4):
            fz += sole_forces[s, c]
            row[_F0 + 4 * s + c] = sole_forces[s, c]
            row[_C0 + 8 * s + 2 * c] = corners[s, c, 0]
            row[_C0 + 8 * s + 2 * c + 1] = corners[s, c, 1]
        row[_FZL + s] = fz
    row[_NSAT] = nsat
    for i in range(3):
        row[_RH + i] = signals[1 + i]
    for i in range(n):
        j = perm[i]
        row[_DQ + 3 * i] = q[j] - q0[j]
        row[_DQ + 3 * i + 1] = dq[j] - dq0[j]
        row[_DQ + 3 * i + 2] = tau_sat[j]
        row[_Q + 2 * i] = q[i]
        row[_Q + 2 * i + 1] = dq[i]
    row[_Z0] = zmp0[0]
    row[_Z0 + 1] = zmp0[1]
    return tau_sat, finite


def _fallen(plant: Plant, s: State, cfg: Config, check_contacts: bool,
            cos_max_tilt: float) -> bool:
    """Trunk tilt, pelvis height above the ground, or (every few steps) a non-foot body on the
    ground."""
    x, y, z, w = s.base_quat.tolist()
    nx, ny, nz = plant.normal
    up = (2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y))  # pelvis z axis
    if up[0] * nx + up[1] * ny + up[2] * nz < cos_max_tilt:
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
    """Summary row of ``rows`` (balance columns filled) for a run of ``cfg`` (used by plants
    that run their own loop, e.g. :mod:`bipedrl.toy`)."""
    from bipedrl.recording.summary import summarize as _summarize

    meta = {**config_meta(cfg, status, wall), "robot_mass_kg": round(mass, 6),
            "fall_time_s": fall_time}
    if built is not None:
        meta.update(step_length_m=built.reference.step_length_m,
                    step_period_s=built.reference.step_period_s)
    return _summarize(rows, meta, cfg.dt)
