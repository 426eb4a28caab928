"""The one place the typed config is unpacked: plant, model, controller, reference, start.

:func:`build` returns a :class:`Built` run: the plant (the "real" robot, PyBullet), the
controller of Fig. 4 with its own model (Pinocchio, possibly mis-estimated), the reference
it tracks, and the initial state with the pads already in equilibrium (``sink``, ``tilt``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from bipedrl.config import LINK_GROUPS, Config
from bipedrl.control.hybrid import HybridController
from bipedrl.errors import ConfigError
from bipedrl.gait.reference import GaitReference, StandReference
from bipedrl.recording.policyfile import read_state_dict
from bipedrl.robot.frames import matrix_to_quat, quat_to_matrix
from bipedrl.robot.joints import URDF_JOINTS, from_paper
from bipedrl.robot.params import RobotParams
from bipedrl.sim.biped import Biped
from bipedrl.sim.ground import Block
from bipedrl.state import InitialState

if TYPE_CHECKING:
    from bipedrl.control.base import Learner, Tracking


def standing_posture(knee_bend: float) -> np.ndarray:
    """q (18,) standing with both knees bent by ``knee_bend`` rad, feet flat, trunk upright."""
    q = np.zeros(len(URDF_JOINTS))
    for side in ("left", "right"):
        q[URDF_JOINTS.index(f"{side}_knee")] = knee_bend
        q[URDF_JOINTS.index(f"{side}_hip_pitch")] = -knee_bend / 2
        q[URDF_JOINTS.index(f"{side}_ankle_pitch")] = -knee_bend / 2
    return q


def _centred(plant: Biped, q: np.ndarray, iterations: int = 4) -> np.ndarray:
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
        (p_sole, _), _ = plant.sole_pose_in_base(qq)  # poses the plant's robot at qq
        return float(plant.com()[0] - p_sole[0] - target)

    lean, h = 0.0, 1e-4
    for _ in range(iterations):
        e = offset(lean)
        lean -= e * h / (offset(lean + h) - e)
    out = q.copy()
    out[ia] += lean
    out[ih] -= lean
    return out


@dataclass
class Built:
    """Everything one run needs, built from its config."""

    cfg: Config
    plant: Biped
    controller: HybridController
    reference: StandReference | GaitReference
    init: InitialState
    """Where every episode starts (world frame, planned on flat ground)."""
    sink: float
    """m, the pads' equilibrium deflection at t = 0 (:meth:`Biped.preload`)."""
    pivot: np.ndarray
    """(3,) the world point about which the flat-ground start is rotated onto the slope."""
    tilt: tuple[float, float]
    """rad, the pads' equilibrium rocking at t = 0 about the ground x and y axes."""
    paper_side: str
    """The leg the paper's joint numbering follows at t = 0 (the support leg)."""

    def reset(self) -> None:
        """Put the plant at the start of an episode."""
        self.plant.reset(self.init, pivot=self.pivot, sink=self.sink, tilt=self.tilt)


def build(cfg: Config, out_dir: Path) -> Built:
    """Plant, model, controller and reference for ``cfg``."""
    from bipedrl.model.dynamics import RobotModel

    plant_params = RobotParams()
    err = cfg.robot.model_error
    groups = {"trunk": err.trunk, "legs": err.legs, "arms": err.arms}
    mass = {n: g.mass for k, g in groups.items() for n in LINK_GROUPS[k] if g.mass != 1.0}
    inertia = {n: g.inertia for k, g in groups.items() for n in LINK_GROUPS[k]
               if g.inertia != 1.0 or g.mass != 1.0}
    model_params = plant_params.scaled(cfg.robot.model_mass_scale, cfg.robot.model_inertia_scale,
                                       mass, inertia)
    gait = None
    if cfg.gait.kind != "stand":
        from bipedrl.experiment.gaitcache import plan_cached
        from bipedrl.gait.config import gait_for_run

        gait = plan_cached(plant_params, gait_for_run(cfg.gait, cfg.dt, cfg.duration))
    plant = make_plant(cfg, plant_params, out_dir, _height_step(cfg, plant_params, gait))
    model = RobotModel(model_params)
    dq_paper = np.zeros(18)
    dq_paper[: len(cfg.disturbance.dq0_paper)] = cfg.disturbance.dq0_paper
    dq_paper *= cfg.disturbance.dq0_sign
    reference: StandReference | GaitReference
    if gait is None:
        q0 = _centred(plant, standing_posture(cfg.gait.knee_bend))
        reference = StandReference(q0)
        soles = plant.sole_pose_in_base(q0)
        nominal = InitialState(q=q0, dq=np.zeros(18),
                               base_pos=np.array([0.0, 0.0, -min(p[2] for p, _ in soles)]),
                               base_quat=np.array([0.0, 0.0, 0.0, 1.0]),
                               base_lin_vel=np.zeros(3), base_ang_vel=np.zeros(3))
        support0 = "left"
    else:
        support0 = str(gait.support[0])
        nominal = InitialState(q=gait.q0[0], dq=gait.dq0[0], base_pos=gait.base_pos[0],
                               base_quat=gait.base_quat[0], base_lin_vel=gait.base_lin_vel[0],
                               base_ang_vel=gait.base_ang_vel[0])
        reference = GaitReference(gait, plant.R_gw, _support_sole(gait, support0))
    paper_side = support0 if support0 in ("left", "right") else "left"
    pivot = _sole_world(plant, nominal, paper_side)
    if cfg.terrain.start == "upright" and gait is not None:
        nominal = _upright(plant, nominal, pivot, gait.left_weight[0])
    init = _anchored(plant, nominal, nominal.q + from_paper(dq_paper, paper_side),  # type: ignore[arg-type]
                     paper_side)
    target = None if isinstance(reference, StandReference) else reference.gait.sole_forces0[0]
    sink, tilt = plant.preload(init, pivot, target)
    gait_ref = reference.gait if isinstance(reference, GaitReference) else None
    b = Built(cfg, plant, make_controller(cfg, model, gait_ref), reference, init, sink, pivot,
              tilt, paper_side)
    if isinstance(reference, StandReference):
        # Nominal ZMP of the standing posture: the ground projection of the model's COM with
        # the nominal q0 placed as the robot will be (on a slope: projection along gravity).
        plant.reset(nominal, pivot=pivot, sink=sink, tilt=tilt)
        reference.ref.zmp0 = model.com(plant.sense())[:2].copy()
    return b


def make_plant(cfg: Config, params: RobotParams, out_dir: Path, block: Block | None) -> Biped:
    """The plant of ``cfg.sim.engine`` (issue 29): PyBullet's :class:`Biped` or MuJoCo's
    :class:`~bipedrl.sim.mujoco_plant.MujocoBiped`, the same arguments. The MuJoCo module is
    imported only here, only for a MuJoCo run (a PyBullet run never loads MuJoCo)."""
    cls: type = Biped
    extra = {}
    if cfg.sim.engine == "mujoco":
        from bipedrl.sim.mujoco_plant import MujocoBiped

        cls, extra = MujocoBiped, {"timeconst": cfg.sim.mujoco_timeconst}
    return cls(params, cfg.contact, cfg.terrain, cfg.dt, str(out_dir),
               payload_kg=cfg.disturbance.payload_kg, seed=cfg.seed, block=block, **extra)


def _height_step(cfg: Config, params: RobotParams, gait) -> Block | None:
    """The block of ``terrain.height_step`` under its footstep, in the ground frame (None: off).

    The gait's footprints are on the flat ground; the plant places the start rotated by R_gw
    about the support sole at t = 0 and moves it onto the plane (:meth:`Biped.reset`), which
    shifts every ground-frame (x, y) by (R_gwᵀ·pivot − pivot)_xy, the same for the block."""
    hs = cfg.terrain.height_step
    if hs.height == 0.0:
        return None
    from bipedrl.gait.landings import landings
    from bipedrl.robot.frames import ground_rotation
    from bipedrl.robot.urdf import foot_sole_offset
    from bipedrl.sim.ground import footstep_block

    steps = landings(gait) if gait is not None else []
    if not 1 <= hs.step <= len(steps):  # validate.py refuses it first; a safeguard
        raise ConfigError(f"terrain.height_step.step={hs.step}: not a footstep of this gait "
                          f"(1..{len(steps)})")
    a = steps[hs.step - 1]
    corners = params.sole_sensor_positions() + foot_sole_offset(params)  # (4, 3) foot frame
    block = footstep_block(a.at, a.lift_off, a.next_landing, corners, hs.height)
    side = str(gait.support[0])
    pivot = _flat_sole(gait, side if side in ("left", "right") else "left")
    R = ground_rotation(cfg.terrain.slope_x_deg, cfg.terrain.slope_y_deg)
    shift = R.T @ pivot - pivot
    return block.shifted(float(shift[0]), float(shift[1]))


def _flat_sole(gait, side: str) -> np.ndarray:
    """The nominal sole origin of ``side`` at t = 0 (flat ground), m: the pivot of
    :func:`_sole_world` (both are that sole's origin)."""
    return np.asarray(gait.foot_pos[0, 0 if side == "left" else 1], float)


def _support_sole(gait, support: str) -> np.ndarray:
    if support == "double":
        return gait.foot_pos[0].mean(axis=0)
    return gait.foot_pos[0, 0 if support == "left" else 1]


def _sole_world(plant: Biped, init: InitialState, side: str) -> np.ndarray:
    """World position of the sole origin of ``side`` for ``init`` on flat ground."""
    p_s, _ = plant.sole_pose_in_base(init.q)[0 if side == "left" else 1]
    return init.base_pos + quat_to_matrix(init.base_quat) @ p_s


def _anchored(plant: Biped, nominal: InitialState, q: np.ndarray, side: str) -> InitialState:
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


def _upright(plant: Biped, nominal: InitialState, pivot: np.ndarray, w_left: float,
             iterations: int = 8) -> InitialState:
    """``nominal`` (planned on flat ground) as the robot stands upright on the inclined ground
    (``terrain.start=upright``), in the ground frame :meth:`Biped.reset` rotates by R_gw.

    Each sole is where the reset would put it (rotated with the ground about ``pivot`` onto
    the plane); the pelvis keeps its planned (world) orientation, and its position is the
    planned one moved by the soles' offsets from their planned places weighted by the
    nominal load share (``w_left`` of the left foot): the pelvis target of q_ref's footholds
    at t = 0, so q_ref starts on its own reference, where the perpendicular start blends the
    pelvis from the slope's normal to the vertical over its first second. The legs' six
    joints each are solved by Newton's method on the plant's forward kinematics (sole
    position and orientation)."""
    R, on_plane = plant.placement(pivot)  # Biped.reset's map of a flat-ground point
    n = R[:, 2]
    Rb = quat_to_matrix(nominal.base_quat)
    soles = plant.sole_pose_in_base(nominal.q)
    flat = [nominal.base_pos + Rb @ p for p, _ in soles]
    offset = w_left * (on_plane(flat[0]) - flat[0]) + (1.0 - w_left) * (on_plane(flat[1])
                                                                      - flat[1])
    p_pel = nominal.base_pos + offset  # world, the pelvis orientation Rb unchanged
    # each sole's target in the pelvis frame
    want = [(Rb.T @ (on_plane(f) - p_pel), Rb.T @ R @ Rb @ Rs) for f, (_, Rs) in
            zip(flat, soles, strict=True)]
    q = nominal.q.copy()
    h = 1e-4  # rad: central differences (the engine's link poses are single precision)
    for _ in range(iterations):
        err = _sole_errors(plant, q, want)
        if max(float(np.abs(e).max()) for e in err) < 1e-7:
            break
        for i, e in enumerate(err):
            J = np.empty((6, 6))
            for j in range(6):
                dq = np.zeros_like(q)
                dq[6 * i + j] = h
                J[:, j] = (_sole_errors(plant, q + dq, want)[i]
                           - _sole_errors(plant, q - dq, want)[i]) / (2 * h)
            q[6 * i:6 * i + 6] -= np.linalg.solve(J, e)
    # the world pose (p_pel, Rb) in the ground frame that Biped.reset rotates by R about pivot
    base_pos = pivot + R.T @ (p_pel - pivot + float(n @ pivot) * n)
    return dataclasses.replace(nominal, q=q, base_pos=base_pos,
                               base_quat=matrix_to_quat(R.T @ Rb),
                               base_lin_vel=R.T @ nominal.base_lin_vel,
                               base_ang_vel=R.T @ nominal.base_ang_vel)


def _sole_errors(plant: Biped, q: np.ndarray, want) -> list[np.ndarray]:
    """(6,) error of each sole's pose in the pelvis frame at ``q`` from ``want`` (position, m;
    orientation, the rotation vector of R_wantᵀ R, rad)."""
    import pinocchio as pin

    out = []
    for (p, Rs), (pw, Rw) in zip(plant.sole_pose_in_base(q), want, strict=True):
        out.append(np.concatenate([p - pw, pin.log3(Rw.T @ Rs)]))
    return out


def make_controller(cfg: Config, model, gait=None) -> HybridController:
    """The mix of Fig. 4 named by ``cfg.controller`` (``gait``: the nominal gait, for q_ref)."""
    from bipedrl.control.compensator.term import Compensator
    from bipedrl.control.p2_gate import GatedCompensator

    c = cfg.controller
    P1: Tracking
    if c.tracking == "pd":
        from bipedrl.control.pd import JointPD

        P1 = JointPD(c, model)
    else:
        from bipedrl.control.gains import joint_gains, swing_gains
        from bipedrl.control.tracking import ComputedTorque

        P1 = ComputedTorque(model, *joint_gains(c.gains), update_model=not c.qref,
                            observer_tau=c.observer_tau, dt=cfg.dt,
                            swing=swing_gains(c.gains), swing_force=c.gains.swing_force,
                            observer_rows=c.observer_rows)
    comp = None
    if c.compensator.kind != "none":
        comp = Compensator(make_learner(cfg), c.compensator.distribution,
                           cfg.balance.zmp_error_limit, cfg.balance.graded, c.compensator.learn)
    P2: Learner | None = comp
    P3 = None
    if c.impact:
        from bipedrl.control.impact import ImpactController
        from bipedrl.robot.urdf import foot_sole_offset

        P3 = ImpactController(model, c.p3.gains(), cfg.dt, foot_sole_offset(model.params))
    # Sect. 4.4: q_ref; with it P2 and P3 act through q_ref (control/hybrid.py), P2 gated by
    # the sensed phase
    qref = None
    if c.qref:
        from bipedrl.control.qref import FootholdQRef

        if gait is None:
            raise ValueError("controller.qref=true needs a gait (not gait=stand)")
        qref = FootholdQRef(model, gait, c.stabilizer, cfg.dt)
        if comp is not None:
            P2 = GatedCompensator(comp, qref, cfg.dt)
    residual = None
    if c.residual.load:  # the modern P2: a trained residual on q_ref's output (hybrid_residual)
        from bipedrl.control.residual import NumpyPolicy, Residual, policy_path

        residual = Residual(c.residual, gait, cfg.dt,
                            NumpyPolicy.load(policy_path(c.residual.load)))
    return HybridController(P1, P2, P3, qref, residual)


def make_learner(cfg: Config, **garic_extra):
    """The compensator's learner for ``cfg.controller.compensator`` (PI or GARIC; ``None``
    for ``none``), resumed from ``compensator.load`` when set. ``garic_extra``: GARIC settings
    a plant imposes (the toy's fall guard). The learners are numpy; ``policy.pt`` is read
    without torch (:mod:`bipedrl.recording.policyfile`)."""
    k = cfg.controller.compensator
    if k.kind == "none":
        return None
    learner: Any
    if k.kind == "pi":
        from bipedrl.control.compensator.pi import PICompensator

        learner = PICompensator(k.pi, dt=cfg.dt)
    else:
        from bipedrl.control.compensator.garic import GaricCompensator

        learner = GaricCompensator(dataclasses.replace(k.garic, **garic_extra), seed=cfg.seed)
    if k.load:
        learner.load_state_dict(read_state_dict(k.load))
    return learner


def torque_limits(cfg: Config) -> np.ndarray:
    """(18,) actuator limits, N·m, URDF order: legs ``torque_limit_leg``, waist and arms
    ``torque_limit_upper``."""
    leg = np.array([n.startswith(("left_", "right_")) and "shoulder" not in n and "elbow" not in n
                    for n in URDF_JOINTS])
    return np.where(leg, cfg.robot.torque_limit_leg, cfg.robot.torque_limit_upper)
