"""One run of the biped: build it, step it through :mod:`~bipedrl.experiment.loop`, record.

    plant.sense() -> State -> controller.torques(State, Reference) -> saturate -> plant.apply()

The agent copies one float row per step into a buffer; every ``FLUSH`` steps the rows go to
the :class:`~bipedrl.recording.writer.RunWriter` (metrics.csv and log.mcap, written by a child
process). Whatever ends the run — the end of the episode, a fall, NaN in the state,
Ctrl-C/SIGTERM, an exception — the writer is closed and ``summary.csv`` is written with the
status that says what happened. ``plant=toy`` and ``plant=none`` go to
:mod:`~bipedrl.experiment.toy` and :mod:`~bipedrl.experiment.nominal`.
"""

from __future__ import annotations

import contextlib
import logging
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from bipedrl.balance.support import SupportDetector
from bipedrl.config import Config, to_yaml
from bipedrl.control.hybrid import HybridController
from bipedrl.experiment.build import Built, build, torque_limits
from bipedrl.experiment.loop import FLUSH, Diverged, EpisodeEnd, Loop
from bipedrl.interrupts import StopOnce, interrupt_inside
from bipedrl.jit import compile_seconds, leaf_kernel
from bipedrl.recording.balance import derive_balance
from bipedrl.recording.columns import COL, LEARNING_COLUMNS, N_METRICS, PHASES, SUPPORTS
from bipedrl.recording.policyfile import write_state_dict
from bipedrl.recording.scene import scene_update
from bipedrl.recording.summary import (
    LEARNING_STEP_COLUMNS,
    config_meta,
    learning_row,
    learning_steps,
    write_setup_summary,
)
from bipedrl.recording.writer import RunWriter, WriterError
from bipedrl.robot.frames import matrix_to_quat
from bipedrl.robot.joints import URDF_JOINTS, paper_to_urdf
from bipedrl.state import State

log = logging.getLogger("bipedrl")
FALL_CHECK = 10  # steps between (costlier) ground-contact fall checks


def run(cfg: Config, out_dir: str | Path, multirun: bool = False,
        in_process_writer: bool = False, clock: Callable[[str], None] | None = None,
        on_built: Callable[[Built], None] | None = None) -> dict:
    """Run ``cfg`` into ``out_dir``; returns the summary row (also written to summary.csv).
    ``clock``: the loop's timing hook; ``on_built``: called with the built run before its first
    step (both for :mod:`bipedrl.bench`)."""
    if cfg.plant == "toy":
        from bipedrl.experiment.toy import run_toy

        return run_toy(cfg, Path(out_dir), in_process_writer=in_process_writer, clock=clock)
    if cfg.plant == "none":
        from bipedrl.experiment.nominal import run_nominal

        return run_nominal(cfg, Path(out_dir))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall0 = time.perf_counter()
    compiled0 = compile_seconds()
    yaml_text = to_yaml(cfg)
    stop = StopOnce().install()  # a 2nd Ctrl-C / SIGTERM waits for summary.csv (issue 14)
    try:
        built = build(cfg, out)
        if on_built is not None:
            on_built(built)
        plant = built.plant
        writer = open_writer(cfg, out, built, in_process_writer, yaml_text)
    except BaseException as e:  # interrupted (or failed) while setting up: still a summary
        status = "interrupted" if interrupt_inside(e) else "error"
        try:
            write_setup_summary(cfg, out, status, time.perf_counter() - t_wall0)
        finally:
            stop.restore()
        if status == "interrupted":
            return pd.read_csv(out / "summary.csv").iloc[0].to_dict()
        if isinstance(e, WriterError):  # metrics.csv / log.mcap could not even be opened
            log.error("run failed: %s", e)
            return pd.read_csv(out / "summary.csv").iloc[0].to_dict()
        raise
    end = EpisodeEnd("completed", math.nan, 0, math.nan)
    learner = built.controller.P2.learner if built.controller.P2 is not None else None
    agent = BipedAgent(built, writer, keep_episode=learner is not None)
    loop = Loop(plant, agent, clock)
    learning: list[dict] = []
    per_step: list[dict] = []  # learning_steps.csv (walks)
    episodes = None
    if cfg.episodes > 1 and _show_progress(cfg, multirun, cfg.episodes * (
            cfg.duration or built.reference.duration)):
        from bipedrl.progress import bar

        episodes = bar(total=cfg.episodes, desc=f"{cfg.name} episodes", unit="episode",
                       disable=False, position=0)
    try:
        for ep in range(cfg.episodes):
            end = _episode(built, agent, loop, ep, multirun)
            if episodes is not None:
                episodes.update(1)
            if learner is not None:
                row, steps = _learning(cfg, agent, ep, end)
                learning.append(row)
                per_step += steps
                if cfg.episodes > 1 and (ep % 10 == 9 or ep == 0 or ep == cfg.episodes - 1):
                    L = learning[-1]
                    log.info("episode %d/%d %s  ZMP error RMS %.1f mm  R %.2f  σ %.2f N·m",
                             ep + 1, cfg.episodes, end.status, 1e3 * L["zmp_err_rms"],
                             L["r_fraction"], L["sigma_mean"])
            if end.status not in ("completed", "fell"):  # a fall ends the episode only:
                break  # the next one restarts the walk with the weights learned so far
    except KeyboardInterrupt:
        end.status = "interrupted"
    except Diverged:
        end.status = "diverged"
    except WriterError:  # metrics.csv or log.mcap cannot be written: the run cannot go on
        end.status = "error"
    except BaseException as e:
        if not interrupt_inside(e):
            end.status = "error"
            raise
        end.status = "interrupted"
    finally:
        if episodes is not None:
            episodes.close()
        try:
            if not math.isfinite(end.loop_us):  # cut short: the loop time of what ran
                end.loop_us = loop.loop_us
            if end.status == "completed" and end.steps == 0:  # nothing ran: not a result
                end.status = "error"
                log.error("run failed: no control step was simulated (duration %g s, dt %g s)",
                          cfg.duration, cfg.dt)
            if learner is not None:  # the learner's state and its curve, whatever ended it
                try:
                    _save_learning(out, learner, learning, per_step)
                except OSError as e:  # a full disk: say so, and still close the run's files
                    log.error("run failed: policy.pt / learning.csv not written: %s", e)
                    end.status = "error"
            meta = _meta(cfg, built, end, time.perf_counter() - t_wall0)
            with contextlib.suppress(WriterError):  # then summary.csv says error (writer.py)
                writer.close(meta)
            plant.close()
            if writer.error is not None:
                end.status = "error"
                log.error("run failed: %s", writer.error)
            log.info("status=%s  wall=%.1fs  loop=%.0f µs/step", end.status,
                     meta["wall_time_s"], end.loop_us)
            compiled, seconds = (a - b for a, b in zip(compile_seconds(), compiled0,
                                                       strict=True))
            if compiled:
                log.info("compiled %d kernels in %.1f s (cached on disk for the next runs)",
                         compiled, seconds)
        finally:
            stop.restore()
    return writer.result()


def open_writer(cfg: Config, out: Path, built: Built, in_process_writer: bool = False,
                yaml_text: str | None = None) -> RunWriter:
    """The recorder of a run of ``built`` into ``out`` (metrics.csv, log.mcap; summary.csv at
    its close): also the Gymnasium env's, when it records (:mod:`bipedrl.envs`)."""
    plant = built.plant
    if yaml_text is None:
        yaml_text = to_yaml(cfg)
    return RunWriter(out, yaml_text, plant.link_names,
                     scene_update(plant.params, matrix_to_quat(plant.R_gw), _drawn_step(plant)),
                     write_mcap=cfg.recording.mcap, in_process=in_process_writer,
                     z1_margin=cfg.balance.z1_margin, dt=cfg.dt,
                     zmp_error_limit=cfg.balance.zmp_error_limit, body_urdf=plant.urdf_path,
                     tf_every=max(1, int(round(cfg.recording.tf_period / cfg.dt))),
                     keep_steps=cfg.gait.kind != "stand")


def _save_learning(out: Path, learner, learning: list[dict], per_step: list[dict]) -> None:
    """policy.pt (the learner's state dict in torch's format, written without torch),
    learning.csv (one row per episode) and, for walks, learning_steps.csv (one row per step)."""
    write_state_dict(out / "policy.pt", learner.state_dict())
    pd.DataFrame(learning, columns=LEARNING_COLUMNS).to_csv(out / "learning.csv", index=False)
    if per_step:
        pd.DataFrame(per_step, columns=LEARNING_STEP_COLUMNS).to_csv(
            out / "learning_steps.csv", index=False)


def _meta(cfg: Config, b: Built, end: EpisodeEnd, wall: float) -> dict:
    pad = b.plant.pad
    return {
        **config_meta(cfg, end.status, wall), "robot_mass_kg": round(b.plant.mass, 6),
        "fall_time_s": end.fall_time,
        "pad_deflection_mm": 1e3 * pad.mean_deflection() if pad is not None else math.nan,
        "step_length_m": b.reference.step_length_m, "step_period_s": b.reference.step_period_s,
        "loop_us_per_step": end.loop_us,
    }


def _episode(b: Built, agent: BipedAgent, loop: Loop, ep: int, multirun: bool) -> EpisodeEnd:
    """One episode of the loop from the start state; rows go to the writer every FLUSH. The
    learner (if any) keeps its weights across episodes and closes each one (a fall ends its TD
    chain)."""
    cfg = b.cfg
    n = int(round((cfg.duration or b.reference.duration) / cfg.dt))
    b.reset()
    b.controller.reset_episode()
    agent.begin(ep, n)
    bar = _progress(cfg, n, multirun, position=1 if cfg.episodes > 1 else 0)
    loop.progress = bar.update if bar is not None else None
    try:
        end = loop.episode(n)
    finally:
        if bar is not None:
            bar.close()
    b.controller.end_episode(end.status == "fell")
    return end


def _learning(cfg: Config, agent: BipedAgent, ep: int, end: EpisodeEnd
              ) -> tuple[dict, list[dict]]:
    """The episode's row of learning.csv and its steps' rows of learning_steps.csv (the balance
    columns derived here as the writer does)."""
    rows = agent.rows[:end.steps].copy()
    derive_balance(rows, cfg.balance.z1_margin, cfg.balance.zmp_error_limit)
    steps = learning_steps(ep, end.status, rows) if cfg.gait.kind == "walk" else []
    return learning_row(ep, end.status, rows), steps


def _drawn_step(plant) -> tuple[np.ndarray, np.ndarray, float] | None:
    """The plant's height step as the scene draws it (centre world, size, height), m."""
    if plant.block is None:
        return None
    centre, size = plant.block.cube()
    return plant.R_gw @ centre, size, plant.block.height


class BipedAgent:
    """The biped's side of the loop: support detection, the controller, the metrics row with
    torque saturation, pushes, and the fall check."""

    def __init__(self, b: Built, writer: RunWriter, keep_episode: bool = True):
        """``keep_episode``: keep the episode's rows (:attr:`rows`, a learner's curve needs
        them); otherwise only the FLUSH rows not yet handed to the writer are held, so the
        memory does not grow with the run (issue 30)."""
        cfg = b.cfg
        self.keep_episode = keep_episode
        self.b, self.writer = b, writer
        self.plant, self.ctrl, self.ref_src = b.plant, b.controller, b.reference
        self.lim = torque_limits(cfg)
        self.perms = {"left": paper_to_urdf("left"), "right": paper_to_urdf("right")}
        pushes = list(cfg.disturbance.pushes)
        impulses = list(cfg.disturbance.impulses)
        extra = cfg.disturbance.test_push.as_impulse()
        if extra is not None:
            impulses.append(extra)
        if impulses:  # impulses at a phase of a step of the gait
            gait = getattr(b.reference, "gait", None)
            strikes = [] if gait is None else [float(t) for t in gait.heel_strike_times]
            pushes += [i.as_push(strikes, b.reference.step_period_s) for i in impulses]
        self.pushes = [(p.start, p.start + p.duration, p.link, np.array(p.force),
                        np.array(p.point)) for p in pushes]
        self.cos_max_tilt = math.cos(math.radians(cfg.fall.max_tilt_deg))
        self.min_pelvis = cfg.fall.min_pelvis_height
        self.contacts = cfg.fall.non_foot_contact
        # q_ref's desired ZMP p_d (zmpd_x, zmpd_y), where the controller runs a q_ref
        self.qref = self.ctrl.qref if isinstance(self.ctrl, HybridController) else None
        self._no_pd = np.full(2, np.nan)  # the p_d recorded without a q_ref (empty columns)
        self.dt = cfg.dt
        self.begin(0, 0)

    def begin(self, ep: int, n: int) -> None:
        self.ep = ep
        self.rows = np.full((n if self.keep_episode else min(n, FLUSH), N_METRICS), np.nan)
        self.base = 0  # the step of rows[0]
        self.flushed = 0
        self.side = self.b.paper_side
        self.support = SupportDetector()
        self.k_plan = 0  # the plan sample of the step (:meth:`control`)

    def control(self, k: int, s: State) -> np.ndarray:
        s.support = self.support.update(s.foot_normal_force())
        # the plan's sample: k, or the gait clock's where phases go by contact (issue 27)
        self.k_plan = kp = k if self.qref is None else self.qref.plan_step(k)
        self.ref = ref = self.ref_src.at(kp)
        return self.ctrl.torques(s, ref)

    def record(self, k: int, s: State, tau: np.ndarray) -> np.ndarray:
        if s.support in ("left", "right"):
            self.side = s.support  # the paper's numbering follows the support leg
        ref0 = self.ref
        ref = self.ctrl.ref or ref0  # q_ref where the controller made one
        # dq_<i> = q − q_ref where the controller made one, the modification q_ref − q0 beside it
        tau_sat = np.empty(18)
        row = self.rows[k - self.base]
        finite = _record_step(
            row, tau_sat, s.t, self.ep,
            PHASES.index(self.ref_src.phase_at(self.k_plan)), SUPPORTS.index(s.support),
            (s.base_pos, s.base_quat, s.sole_forces, s.corner_points, s.corner_forces, s.q,
             s.dq),  # the fields of Measured, then those of Tracked (tuples: see _record_step)
            self.ctrl.signals(), tau, self.lim,
            (ref.q0, ref.dq0, ref.zmp0, ref0.q0, self._no_pd if self.qref is None
             else self.qref.p_d), self.perms[self.side], ref is not ref0, self.k_plan * self.dt)
        if not finite:
            raise Diverged(f"non-finite state or torque at t = {s.t:.3f} s")
        self.ctrl.applied(tau_sat)
        for t0, t1, link, force, point in self.pushes:
            if t0 <= s.t < t1:
                self.plant.push(link, force, point)
        return tau_sat

    def fallen(self, k: int, s: State) -> bool:
        """Trunk tilt, pelvis height above the ground, or (every few steps) a non-foot body on
        the ground."""
        plant = self.plant
        if plant.pelvis_up(s.base_quat) < self.cos_max_tilt:
            return True
        if plant.ground_height(s.base_pos) < self.min_pelvis:
            return True
        return bool(k % FALL_CHECK == 0 and self.contacts and plant.non_foot_contact())

    def flush(self, upto: int) -> None:
        b = self.base
        if upto > self.flushed:  # COM and /tf: the writer derives them
            self.writer.rows(self.rows[self.flushed - b:upto - b])
        self.flushed = max(self.flushed, upto)
        if not self.keep_episode and self.flushed == b + len(self.rows):  # all handed over:
            self.base = self.flushed  # the buffer holds the next FLUSH steps, unwritten (nan)
            self.rows.fill(np.nan)


def _show_progress(cfg: Config, multirun: bool, seconds: float) -> bool:
    """recording.progress: ``on``, ``off``, or ``auto``: on a terminal, not in a sweep, for
    work of at least 2 s simulated (a few seconds of wall time)."""
    mode = cfg.recording.progress
    return mode == "on" or (mode == "auto" and not multirun and sys.stderr.isatty()
                            and seconds >= 2.0)


class SimBar:
    """The progress of an episode in simulated seconds, with the real-time factor (tqdm);
    ``update`` takes control steps, as the loop counts them."""

    def __init__(self, n: int, dt: float, desc: str, position: int = 0):
        from bipedrl.progress import bar

        self.dt = dt
        self.t0 = time.perf_counter()
        self.bar = bar(total=round(n * dt, 3), unit="s", desc=desc, disable=False,
                       position=position, bar_format="{desc}: {percentage:3.0f}%|{bar}| "
                        "{n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}{postfix}]")

    def update(self, steps: int) -> None:
        self.bar.update(steps * self.dt)
        wall = time.perf_counter() - self.t0
        if wall > 0:
            self.bar.set_postfix_str(f"{self.bar.n / wall:.2f}× real time", refresh=False)

    def close(self) -> None:
        self.bar.close()


def _progress(cfg: Config, n: int, multirun: bool, position: int = 0) -> SimBar | None:
    if not _show_progress(cfg, multirun, n * cfg.dt):
        return None
    return SimBar(n, cfg.dt, cfg.name, position)


_BASE_T, _F0, _C0 = COL["t"], COL["F1_left"], COL["corner_x_left_1"]
_DQ, _Q, _B = COL["dq_1"], COL[f"q_{URDF_JOINTS[0]}"], COL["base_x"]
_FW = COL["Fx_left"]  # Fx, Fy, Fz of the left, then the right foot (world), N
_QMOD = COL["dqref_1"]  # q_ref − q0, paper numbering (Sect. 4.4)
_ZD = COL["zmpd_x"]  # q_ref's desired ZMP p_d, x then y
assert COL["zmpd_y"] == _ZD + 1
_TP = COL["t_plan"]  # the plan's time τ (the gait clock), s


_EP, _PH, _SU, _FZL, _FZR = COL["episode"], COL["phase"], COL["support"], COL["fz_left"], \
    COL["fz_right"]
_NSAT, _RH, _Z0 = COL["n_saturated"], COL["R_hat"], COL["zmp0_x"]
assert COL["fz_right"] == _FZL + 1 and COL["sigma"] == _RH + 2 and COL["zmp0_y"] == _Z0 + 1


class Measured(NamedTuple):
    """What a metrics row records of the :class:`~bipedrl.state.State` (world frame)."""

    base_pos: np.ndarray  # (3,) m
    base_quat: np.ndarray  # (4,) x, y, z, w
    sole_forces: np.ndarray  # (2, 4) N
    corners: np.ndarray  # (2, 4, 3) sole sensor points, m
    corner_forces: np.ndarray  # (2, 4, 3) N
    q: np.ndarray  # (18,) rad
    dq: np.ndarray  # (18,) rad/s


class Tracked(NamedTuple):
    """What a metrics row records of the reference P1 tracked."""

    q0: np.ndarray  # (18,) q0, or q_ref, rad
    dq0: np.ndarray  # (18,) rad/s
    zmp0: np.ndarray  # (2,) m
    q_nominal: np.ndarray  # (18,) the nominal q0 (q_ref's modification is q0 − this), rad
    p_d: np.ndarray  # (2,) q_ref's desired ZMP, m (nan without a q_ref)


@leaf_kernel
def _record_step(row, tau_sat, t, ep, phase, support, meas, signals, tau, lim, ref, perm,
                 modified, t_plan):  # pragma: no cover - compiled
    """Saturate the torques to ±lim into ``tau_sat`` (18,), fill ``row`` as
    ``tests/reference_kernels.fill_row`` does (with the saturated torques; ``meas`` the fields
    of a :class:`Measured`, ``ref`` those of a :class:`Tracked`, in order: the loop passes
    plain tuples, which Numba's dispatcher types faster than NamedTuples; ``modified``: q0 is a
    q_ref, its modification q0 − q_nominal is recorded; ``t_plan`` the plan's time τ, s) and
    return whether every τ and q is finite. (τ_sat is written into, not returned: a returned
    array costs ≈ 0.4 µs to box.)"""
    base_pos, base_quat, sole_forces, corners, corner_forces, q, dq = meas
    q0, dq0, zmp0, q_nominal, p_d = ref
    n = tau.shape[0]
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
    row[_ZD] = p_d[0]
    row[_ZD + 1] = p_d[1]
    row[_TP] = t_plan
    for s in range(2):  # F of each foot: its corners summed in order from 0 (numpy's sum:
        for a in range(3):  # the sum of four −0.0 is +0.0)
            f = 0.0
            for c in range(4):
                f += corner_forces[s, c, a]
            row[_FW + 3 * s + a] = f
    if modified:
        for i in range(n):
            j = perm[i]
            row[_QMOD + i] = q0[j] - q_nominal[j]
    return finite
