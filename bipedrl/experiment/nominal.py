"""``experiment=nominal``: the nominal gait recorded like a run, with no physics (issue 4).

The run folder gets what a physics run writes — ``metrics.csv``, ``log.mcap`` (``/tf`` of every
URDF link, the scene, the per-step topics) and ``summary.csv`` — plus ``nominal.npz`` (every
:class:`~bipedrl.gait.nominal.NominalGait` array) so that ``bipedrl report`` draws Fig. 6/7
from the folder alone.

Metric rows, per sample k of the gait:

* ``q_*``, ``qd_*`` = q0, q̇0; ``dq_i``, ``dqd_i`` = 0 (the motion IS the nominal);
* ``tau_i`` = nominal joint torques by Pinocchio inverse dynamics with the nominal foot
  wrenches as external forces: τ0 = RNEA(q0, q̇0, q̈0) − Σ_f J_fᵀ w_f (``nominal_torques``);
* F1..F4 of each sole = F_i⁰ (``sole_forces0``); sole corners from the nominal foot poses;
* ``zmp0`` = the PLANNED ZMP p_ref, so the writer's ``zmp_err`` = model ZMP of the nominal
  motion (from F_i⁰ and the corners) − planned ZMP, as issue 4 asks;
* phase ``ssp`` / ``dsp`` and the support from the plan; the paper numbering of ``tau_i``
  follows the support leg (held through double support, as in the physics loop).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin

from bipedrl.config import Config, to_yaml
from bipedrl.experiment.gaitcache import plan_cached
from bipedrl.gait.config import gait_for_run
from bipedrl.gait.nominal import NominalGait
from bipedrl.model.kinematics import BodyModel
from bipedrl.recording.columns import COL, N_METRICS, PHASES, SUPPORTS
from bipedrl.recording.gaitfile import save_gait
from bipedrl.recording.scene import scene_update
from bipedrl.recording.writer import RunWriter
from bipedrl.robot.frames import quat_to_matrix
from bipedrl.robot.joints import URDF_JOINTS, paper_sides, paper_to_urdf
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import foot_sole_offset, urdf_link_names

FOOT_JOINTS = ("left_ankle_roll", "right_ankle_roll")


def _full(body: BodyModel, gait: NominalGait) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, nq), (N, nv), (N, nv) Pinocchio q, v, a of the nominal motion (upright base)."""
    qf = body.q_full(gait.base_pos, gait.q0)
    qf[:, 3:7] = gait.base_quat  # x, y, z, w (identity for the planned gait)
    vf = body.v_full(gait.base_lin_vel, gait.dq0)
    af = body.v_full(gait.base_lin_acc, gait.ddq0)
    return qf, vf, af


def nominal_torques(body: BodyModel, gait: NominalGait) -> tuple[np.ndarray, np.ndarray]:
    """τ0 (N, 18) URDF order, N·m, and the base residual (N, 6) of the inverse dynamics.

    τ = RNEA(q, v, a, f_ext) with f_ext the nominal wrench of each foot (``gait.wrench``:
    world frame, about its sole origin) moved to the foot joint and expressed in the joint
    frame (Pinocchio's convention for external forces). The base rows of τ are the residual:
    ≈ 0 because the foot wrenches add up to the total ground wrench of the motion.
    """
    model, data = body.model, body.data
    qf, vf, af = _full(body, gait)
    jids = [model.getJointId(j) for j in FOOT_JOINTS]
    off = foot_sole_offset(RobotParams())  # sole origin in the foot frame
    tau = np.empty((qf.shape[0], 18))
    res = np.empty((qf.shape[0], 6))
    for k in range(qf.shape[0]):
        pin.forwardKinematics(model, data, qf[k])
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        for f, jid in enumerate(jids):
            oMi = data.oMi[jid]
            R, o = oMi.rotation, oMi.translation
            sole = o + R @ off
            F = gait.wrench[k, f, :3]
            M_o = gait.wrench[k, f, 3:] + np.cross(sole - o, F)
            fext[jid] = pin.Force(R.T @ F, R.T @ M_o)
        t = pin.rnea(model, data, qf[k], vf[k], af[k], fext)
        tau[k] = t[body.iv]
        res[k] = t[:6]
    return tau, res


def link_frames(body: BodyModel, gait: NominalGait, names: list[str],
                idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World positions (n, L, 3) and quaternions x, y, z, w (n, L, 4) of the link frames
    ``names`` at the samples ``idx`` (Pinocchio forward kinematics)."""
    model, data = body.model, body.data
    qf, _, _ = _full(body, gait)
    fids = [model.getFrameId(n, pin.FrameType.BODY) for n in names]
    P = np.empty((len(idx), len(names), 3))
    Q = np.empty((len(idx), len(names), 4))
    for r, k in enumerate(idx):
        pin.framesForwardKinematics(model, data, qf[k])
        for i, fid in enumerate(fids):
            M = data.oMf[fid]
            P[r, i] = M.translation
            Q[r, i] = pin.Quaternion(M.rotation).coeffs()  # x, y, z, w
    return P, Q


def metric_rows(gait: NominalGait, tau: np.ndarray, sensors: np.ndarray) -> np.ndarray:
    """(N, N_METRICS) raw metric rows of the nominal motion (balance columns left to the
    writer). ``tau`` (N, 18) URDF order; ``sensors`` (4, 3) sensor positions in the sole
    frame."""
    n = len(gait.t)
    rows = np.full((n, N_METRICS), np.nan)
    sup = gait.support.astype(str)
    rows[:, COL["t"]] = gait.t
    rows[:, COL["episode"]] = 0
    rows[:, COL["phase"]] = np.where(np.isin(sup, ("left", "right")), PHASES.index("ssp"),
                                     PHASES.index("dsp"))
    rows[:, COL["support"]] = [SUPPORTS.index(s) for s in sup]
    rows[:, COL["com_x"]: COL["com_z"] + 1] = gait.com
    F = gait.sole_forces0  # (N, 2, 4)
    rows[:, COL["F1_left"]: COL["F4_right"] + 1] = F.reshape(n, 8)
    rows[:, COL["fz_left"]] = F[:, 0].sum(axis=1)
    rows[:, COL["fz_right"]] = F[:, 1].sum(axis=1)
    rows[:, COL["n_saturated"]] = 0
    b = COL["dq_1"]
    rows[:, b: b + 54: 3] = 0.0
    rows[:, b + 1: b + 54: 3] = 0.0
    sides = paper_sides(sup)
    for side in ("left", "right"):
        m = sides == side
        rows[m, b + 2: b + 54: 3] = tau[m][:, paper_to_urdf(side)]  # type: ignore[arg-type]
    bq = COL[f"q_{URDF_JOINTS[0]}"]
    rows[:, bq: bq + 36: 2] = gait.q0
    rows[:, bq + 1: bq + 36: 2] = gait.dq0
    rows[:, COL["zmp0_x"]: COL["zmp0_y"] + 1] = gait.zmp_planned
    R = quat_to_matrix(gait.foot_quat)  # (N, 2, 3, 3)
    corners = gait.foot_pos[:, :, None, :] + np.einsum("nfij,kj->nfki", R, sensors)
    c0 = COL["corner_x_left_1"]
    rows[:, c0: c0 + 16] = corners[..., :2].reshape(n, 16)  # left 1..4 (x, y), right 1..4
    rows[:, COL["Fx_left"]: COL["Fx_left"] + 6] = gait.wrench[:, :, :3].reshape(n, 6)  # issue 15
    return rows


def run_nominal(cfg: Config, out_dir: str | Path) -> dict:
    """Plan ``cfg.gait`` at ``cfg.dt`` and record it into ``out_dir``; returns the summary row.

    Writes ``metrics.csv``, ``log.mcap`` (if ``cfg.recording.mcap``), ``summary.csv`` (status
    completed, ``step_length_m``, ``step_period_s``; ``zmp_err_*`` = model − planned ZMP) and
    ``nominal.npz``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_wall0 = time.perf_counter()
    params = RobotParams()
    gait = plan_cached(params, gait_for_run(cfg.gait, cfg.dt, cfg.duration))
    save_gait(gait, out / "nominal.npz")
    body = BodyModel(params)
    tau, _ = nominal_torques(body, gait)
    rows = metric_rows(gait, tau, params.sole_sensor_positions())
    names = urdf_link_names(params)
    writer = RunWriter(out, to_yaml(cfg), names,
                       scene_update(params, np.array([0.0, 0.0, 0.0, 1.0])),
                       write_mcap=cfg.recording.mcap, in_process=True,
                       z1_margin=cfg.balance.z1_margin, dt=cfg.dt,
                       zmp_error_limit=cfg.balance.zmp_error_limit)
    status = "completed"
    try:
        writer.rows(rows)
        every = max(1, int(round(cfg.recording.tf_period / cfg.dt)))
        idx = np.arange(0, len(gait.t), every)
        P, Q = link_frames(body, gait, names, idx)
        writer.tf(gait.t[idx], P, Q)
    except KeyboardInterrupt:
        status = "interrupted"
    finally:
        meta = {
            "experiment": cfg.name, "controller": "none", "contact": "none", "seed": cfg.seed,
            "status": status, "robot_mass_kg": round(params.total_mass(), 6),
            "slope_x_deg": 0.0, "slope_y_deg": 0.0, "episodes": 1, "fall_time_s": math.nan,
            "wall_time_s": time.perf_counter() - t_wall0, "pad_deflection_mm": math.nan,
            "step_length_m": float(gait.step_length_m),
            "step_period_s": float(gait.step_period_s), "loop_us_per_step": math.nan,
        }
        writer.close(meta)
    return pd.read_csv(out / "summary.csv").iloc[0].to_dict()
