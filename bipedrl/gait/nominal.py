"""The nominal walking pattern q0(t), q̇0(t), q̈0(t) and its nominal reactions (Sect. 5).

Method (Kajita et al. 2003, two stages):

1. ZMP preview control of the cart-table model (``preview``) gives a COM trajectory
   whose cart-table ZMP follows the planned ZMP p_ref (smooth transfer in double
   support, ``footsteps``).
2. The full body follows: pelvis upright at constant height (chosen so that the
   standing COM is at ``com_height``), pelvis x, y = COM − standing COM offset, legs by
   analytic IK (``ik``) to flat feet, arms still or counter-swinging, waist 0.
3. Refinement against the multibody model: the model ZMP p_mb of this motion (Pinocchio
   RNEA, ``reactions``) differs from p_ref by e; a second preview pass on −e/ρ (ρ = COM
   displacement per pelvis displacement with the feet fixed) corrects the pelvis.
   Repeated ``refine_iterations`` times.

Velocities and accelerations: base from the exact piecewise-cubic pelvis trajectory,
joints by finite differences of the IK at t ± h (h = 1e-4 s; one-sided at phase
boundaries, where the swing foot may touch down with a velocity jump).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from bipedrl.gait.config import GaitConfig
from bipedrl.gait.footsteps import FootstepPlan, walk_plan
from bipedrl.gait.ik import hip_offsets, leg_ik
from bipedrl.gait.preview import PiecewiseJerk, preview_gains, preview_track
from bipedrl.gait.reactions import (
    ground_wrench,
    moment_about,
    sole_forces,
    split_wrench,
    zmp_from_wrench,
)
from bipedrl.model.kinematics import BodyModel
from bipedrl.robot.joints import N_JOINTS
from bipedrl.robot.params import RobotParams

HALFSTEP_WALK_STEPS = 7
"""The half-step is cut from a walk of this many steps ..."""
HALFSTEP_INDEX = 3
"""... at its 4th step (0-based 3): three steps after the start, three before the stop."""
FD_STEP = 1e-4  # s, finite-difference step of the joint derivatives


@dataclass
class NominalGait:
    """Nominal motion and reactions, sampled every ``dt`` from t = 0 (SI units, world frame)."""

    t: np.ndarray  # (N,) s
    q0: np.ndarray  # (N, 18) rad, URDF order
    dq0: np.ndarray  # (N, 18) rad/s
    ddq0: np.ndarray  # (N, 18) rad/s²
    base_pos: np.ndarray  # (N, 3) m, pelvis frame (= pelvis COM)
    base_quat: np.ndarray  # (N, 4) x, y, z, w
    base_lin_vel: np.ndarray  # (N, 3) m/s
    base_ang_vel: np.ndarray  # (N, 3) rad/s
    base_lin_acc: np.ndarray  # (N, 3) m/s²
    base_ang_acc: np.ndarray  # (N, 3) rad/s²
    support: np.ndarray  # (N,) "left" | "right" | "double"
    swing: np.ndarray  # (N,) swing / landing foot or "none"
    zmp_planned: np.ndarray  # (N, 2) m, p_ref
    zmp_model: np.ndarray  # (N, 2) m, multibody ZMP of the nominal motion = nominal 0_zmp
    com: np.ndarray  # (N, 3) m, multibody COM
    foot_pos: np.ndarray  # (N, 2, 3) m, sole origins of [left, right]
    foot_quat: np.ndarray  # (N, 2, 4) x, y, z, w
    wrench: np.ndarray  # (N, 2, 6) ground wrench [F; M] of each foot at its sole origin
    sole_forces0: np.ndarray  # (N, 2, 4) N, nominal sensor forces F_i⁰ (Fig. 3a order)
    M0: np.ndarray  # (N, 2) N·m, moments (x, y) of the total wrench about 0_zmp (≈ 0)
    F0_landing: np.ndarray  # (N, 6) wrench of the landing foot (0 before touch-down)
    left_weight: np.ndarray  # (N,) share w_L of the reaction on the left foot
    step_length_m: float  # m, foot separation at heel strike (steady steps)
    step_period_s: float  # s, time between heel strikes (steady steps)
    heel_strike_times: np.ndarray  # (k,) s, heel strikes inside the window
    pelvis_height: float  # m
    zmp_rms_iterations: np.ndarray  # (iters+1, 2) m, RMS(p_mb − p_ref) after each pass

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def _arm_angles(cfg: GaitConfig, feet: np.ndarray) -> np.ndarray:
    """(M, 4) [left_shoulder, left_elbow, right_shoulder, right_elbow], rad.

    Counter-swing: shoulder > 0 swings the arm backward, so an arm swings back while
    the foot of its side is ahead.
    """
    M = feet.shape[0]
    out = np.zeros((M, 4))
    out[:, 1] = out[:, 3] = cfg.elbow_angle
    if cfg.arms == "swing":
        lead = (feet[:, 0, 0] - feet[:, 1, 0]) / cfg.step_length  # left ahead > 0
        out[:, 0] = cfg.arm_swing_amplitude * lead
        out[:, 2] = -cfg.arm_swing_amplitude * lead
    return out


def joint_angles(params: RobotParams, cfg: GaitConfig, base_pos: np.ndarray,
                 feet: np.ndarray) -> np.ndarray:
    """(M, 18) joint angles, URDF order, for an upright pelvis at ``base_pos`` (M, 3) and
    flat feet with sole origins ``feet`` (M, 2, 3)."""
    hips = base_pos[:, None, :] + hip_offsets(params)  # (M, 2, 3)
    ankle = feet + np.array([0.0, 0.0, params.geometry.ankle_height])  # foot frames
    q = np.zeros((base_pos.shape[0], N_JOINTS))
    q[:, 0:6] = leg_ik(params, hips[:, 0], ankle[:, 0])
    q[:, 6:12] = leg_ik(params, hips[:, 1], ankle[:, 1])
    q[:, 14:18] = _arm_angles(cfg, feet)  # waist (12, 13) stays 0: trunk upright
    return q


def _pelvis_at(pelvis_xy: PiecewiseJerk, z: float, t: np.ndarray) -> np.ndarray:
    xy = pelvis_xy(t)
    return np.concatenate([xy, np.full((t.shape[0], 1), z)], axis=1)


def _motion(params: RobotParams, cfg: GaitConfig, fp: FootstepPlan, pelvis_xy: PiecewiseJerk,
            z: float, t: np.ndarray) -> dict[str, np.ndarray]:
    """Positions, velocities and accelerations of the whole body at times ``t``."""
    h = FD_STEP
    q = {s: joint_angles(params, cfg, _pelvis_at(pelvis_xy, z, t + s * h), fp.feet(t + s * h))
         for s in (-1, 0, 1, 2)}
    dq = (q[1] - q[-1]) / (2 * h)
    ddq = (q[1] - 2 * q[0] + q[-1]) / h**2
    starts = np.array([s.t0 for s in fp.segments])
    edge = np.min(np.abs(t[:, None] - starts[None, :]), axis=1) < 1e-9  # phase boundaries
    dq[edge] = ((-3 * q[0] + 4 * q[1] - q[2]) / (2 * h))[edge]
    ddq[edge] = ((q[0] - 2 * q[1] + q[2]) / h**2)[edge]
    zeros = np.zeros((t.shape[0], 1))
    return {
        "q": q[0], "dq": dq, "ddq": ddq,
        "base_pos": _pelvis_at(pelvis_xy, z, t),
        "base_vel": np.concatenate([pelvis_xy(t, 1), zeros], axis=1),
        "base_acc": np.concatenate([pelvis_xy(t, 2), zeros], axis=1),
        "feet": fp.feet(t),
    }


def _standing(params: RobotParams, cfg: GaitConfig, body: BodyModel) -> tuple[float, np.ndarray,
                                                                              np.ndarray]:
    """Pelvis height, COM offset (3,) from the pelvis and ρ (2,) = ∂COM/∂pelvis (x, y)
    of the standing pose (feet side by side), with the COM at ``com_height``."""
    half = cfg.foot_spacing / 2
    feet = np.array([[[0.0, half, 0.0], [0.0, -half, 0.0]]])

    def com_of(p: np.ndarray) -> np.ndarray:
        qf = body.q_full(p[None], joint_angles(params, cfg, p[None], feet))
        return body.com(qf)[0]

    z = cfg.com_height
    for _ in range(4):
        off = com_of(np.array([0.0, 0.0, z])) - np.array([0.0, 0.0, z])
        z = cfg.com_height - off[2]
    off = com_of(np.array([0.0, 0.0, z])) - np.array([0.0, 0.0, z])
    d = 0.01
    rho = np.array([
        (com_of(np.array([d, 0.0, z]))[0] - com_of(np.array([-d, 0.0, z]))[0]) / (2 * d),
        (com_of(np.array([0.0, d, z]))[1] - com_of(np.array([0.0, -d, z]))[1]) / (2 * d),
    ])
    return z, off, rho


def plan(params: RobotParams, cfg: GaitConfig,
         progress: Callable[[int, int], None] | None = None) -> NominalGait:
    """The nominal gait for ``cfg`` (a half-step window of a steady walk, or a walk).
    ``progress(done, total)`` is called after each full-body pass (there are
    ``cfg.refine_iterations + 1``)."""
    if cfg.kind == "stand":
        raise ValueError("gait.kind='stand' has no planned motion; use a posture instead")
    if cfg.kind == "walk":
        fp = walk_plan(cfg, cfg.n_steps, cfg.first_swing)
    else:
        fp = walk_plan(cfg, HALFSTEP_WALK_STEPS, first_swing=cfg.halfstep_support)
    body = BodyModel(params)
    z_p, off, rho = _standing(params, cfg, body)

    # 1. cart-table preview control on the planned ZMP
    gains = preview_gains(cfg.preview_dt, cfg.com_height, cfg.preview_horizon,
                          cfg.q_weight, cfg.r_weight)
    n_p = int(np.ceil(fp.duration / cfg.preview_dt - 1e-9))
    ratio = int(round(cfg.preview_dt / cfg.dt))
    tp = np.arange(n_p + 1) * cfg.preview_dt
    t = np.arange(n_p * ratio + 1) * cfg.dt
    pref_p = fp.zmp_ref(tp)
    pelvis_xy = preview_track(gains, pref_p).shifted(-off[:2])

    # 2.-3. full body, multibody ZMP, preview passes on the ZMP error
    pref = fp.zmp_ref(t)
    rms = []
    for it in range(cfg.refine_iterations + 1):
        mot = _motion(params, cfg, fp, pelvis_xy, z_p, t)
        qf = body.q_full(mot["base_pos"], mot["q"])
        W = ground_wrench(body.model, body.data, qf, body.v_full(mot["base_vel"], mot["dq"]),
                          body.v_full(mot["base_acc"], mot["ddq"]))
        zmp = zmp_from_wrench(W)
        rms.append(np.sqrt(np.mean((zmp - pref) ** 2, axis=0)))
        if progress is not None:
            progress(it + 1, cfg.refine_iterations + 1)
        if it == cfg.refine_iterations:
            break
        e_p = zmp[::ratio] - pref_p  # (n_p + 1, 2)
        pelvis_xy = pelvis_xy + preview_track(gains, -e_p / rho)

    # nominal reactions
    w_left = fp.left_weight(t)
    feet = mot["feet"]
    wrench = split_wrench(W, zmp, pref, w_left, fp.zmp_points(feet), feet)
    sensors = params.sole_sensor_positions()
    forces = sole_forces(wrench, sensors)
    M0 = moment_about(W, zmp)[:, :2]
    support, swing = fp.labels(t)
    landing = np.zeros((t.shape[0], 6))
    for f, side in enumerate(("left", "right")):
        m = (support == "double") & (swing == side)
        landing[m] = wrench[m, f]
    com = body.com(qf)

    # steady-step measures and the window
    singles = fp.single_segments()
    hs_times = np.array([s.t1 for s in singles])
    hs_idx = np.round(hs_times / cfg.dt).astype(int)
    sep = np.abs(feet[hs_idx, 0, 0] - feet[hs_idx, 1, 0])[:-1]  # last step closes the feet
    steady_period = float(np.median(np.diff(hs_times))) if len(hs_times) > 2 else cfg.step_period
    if cfg.kind == "walk":
        i0, i1 = 0, t.shape[0] - 1
        x_shift = 0.0
    else:
        seg = singles[HALFSTEP_INDEX]
        tail = cfg.t_double if cfg.halfstep_ds_tail is None else cfg.halfstep_ds_tail
        i0 = int(round(seg.t0 / cfg.dt))
        i1 = int(round((seg.t1 + tail) / cfg.dt))
        if i1 > t.shape[0] - 1:
            raise ValueError(f"gait.halfstep_ds_tail={tail:g} s: the half-step window would end "
                             f"past the walk it is cut from ({t[-1] - seg.t1:.2f} s after its "
                             f"heel strike); use a shorter duration")
        sup_f = 0 if seg.support == "left" else 1
        x_shift = float(feet[i0, sup_f, 0])  # the support foot's sole origin at x = 0
    sl = slice(i0, i1 + 1) if cfg.kind == "walk" else slice(i0, i1)  # window [t0, t0 + T)
    n = sl.stop - sl.start
    shift3 = np.array([x_shift, 0.0, 0.0])
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    in_win = (hs_times >= t[i0] - 1e-9) & (hs_times <= t[i1] + 1e-9)
    return NominalGait(
        t=t[sl] - t[i0], q0=mot["q"][sl], dq0=mot["dq"][sl], ddq0=mot["ddq"][sl],
        base_pos=mot["base_pos"][sl] - shift3, base_quat=quat,
        base_lin_vel=mot["base_vel"][sl], base_ang_vel=np.zeros((n, 3)),
        base_lin_acc=mot["base_acc"][sl], base_ang_acc=np.zeros((n, 3)),
        support=support[sl], swing=swing[sl],
        zmp_planned=pref[sl] - shift3[:2], zmp_model=zmp[sl] - shift3[:2],
        com=com[sl] - shift3, foot_pos=feet[sl] - shift3,
        foot_quat=np.tile([0.0, 0.0, 0.0, 1.0], (n, 2, 1)),
        wrench=wrench[sl], sole_forces0=forces[sl], M0=M0[sl],
        F0_landing=landing[sl], left_weight=w_left[sl],
        step_length_m=float(np.mean(sep)), step_period_s=steady_period,
        heel_strike_times=hs_times[in_win] - t[i0], pelvis_height=z_p,
        zmp_rms_iterations=np.array(rms),
    )


def stick_points(params: RobotParams) -> dict[str, tuple[str, list[float]]]:
    """Points of the stick figure that are not link frames: name -> (link, offset in the link
    frame, m): the sole heel and toe, the hands and the top of the head."""
    g = params.geometry
    return {
        "left_heel": ("left_foot", [-g.l1, 0.0, -g.ankle_height]),
        "left_toe": ("left_foot", [g.l2, 0.0, -g.ankle_height]),
        "right_heel": ("right_foot", [-g.l1, 0.0, -g.ankle_height]),
        "right_toe": ("right_foot", [g.l2, 0.0, -g.ankle_height]),
        "left_hand": ("left_forearm", [0.0, 0.0, -params.links["forearm"].length]),
        "right_hand": ("right_forearm", [0.0, 0.0, -params.links["forearm"].length]),
        "head_top": ("head", [0.0, 0.0, params.links["head"].length]),
    }


def link_positions(params: RobotParams, gait: NominalGait) -> dict[str, np.ndarray]:
    """World positions (N, 3) of every body frame (Pinocchio FK), plus the sole heel and toe
    points ``<side>_heel``, ``<side>_toe``, ``<side>_hand`` and ``head_top``, for Fig. 6."""
    body = BodyModel(params)
    model, data = body.model, body.data
    qf = body.q_full(gait.base_pos, gait.q0)
    frames = [f for f in model.frames if f.type == pin.FrameType.BODY]
    out = {f.name: np.zeros((qf.shape[0], 3)) for f in frames}
    extra = stick_points(params)
    for name in extra:
        out[name] = np.zeros((qf.shape[0], 3))
    fid = {f.name: model.getFrameId(f.name) for f in frames}
    for k in range(qf.shape[0]):
        pin.framesForwardKinematics(model, data, qf[k])
        for name, i in fid.items():
            out[name][k] = data.oMf[i].translation
        for name, (parent, p) in extra.items():
            out[name][k] = data.oMf[fid[parent]].act(np.array(p))
    return out
