"""Sect. 4.4: q_ref by COG balancing on the footholds, the q_ref that walks (issue 11).

q_ref, q̇_ref, q̈_ref each control step from the nominal gait, the sole sensors and the
measured base, by the analytic leg inverse kinematics (:func:`~bipedrl.gait.ik.leg_ik`) of a
pelvis pose and two foot poses. What each part is for was measured on the flat 10-step walk
(issue 11's note; without it P1 alone falls at 6.66 s):

* **footholds**: a foot in contact is held where it touched down (latched at the measured,
  debounced touch-down), and the nominal motion follows the feet where they are: the pelvis,
  the COM and the nominal ZMP 0_zmp are shifted by the offset of the held feet from their
  planned places (by the nominal share of the load in double support, low-passed with
  ``tau_foothold``);
* **pad sink feed-forward** (``pad_feedforward``): a held foot's target is lowered by the
  deflection its pad will have under the nominal load (minus the one it had when it was
  latched), so the body stays level while the weight moves from pad to pad. Without it the
  weight shift rolls the trunk ≈ 10 mrad (the loaded pad sinks 1.8 mm, the other 0) and the
  ZMP leaves the nominal by ≈ 20 mm in single support. (Following the *measured* sink instead
  is unstable in double support: a longer leg takes more load and sinks more.)
* **swing foot aimed at the ground**: its planned path relative to the support sole, in the
  ground frame under the support foot (the support sole's held orientation), raised by the
  support pad's measured deflection — the support sole sits that far below the ground
  surface. Aimed at the sole instead, the tangential landing of the plan arrived 46 ms early
  and bounced. The swing leg is solved from the *measured* pelvis (``swing_from_measured``):
  the trunk tilts a little under the ankle control below, and a swing leg hung from the
  pelvis target then landed 30–75 ms early at up to 2 kN — and from the pelvis target moved by
  its low-passed position error (``swing_pelvis_tau``: the slow ≈ 2 mm error put the foot
  that much below its aim on the 3° downhill). A foot still in the air at the end
  of its nominal swing descends along the ground normal at ``descent_speed``; one that lands
  early stops (it is held); one that loses its contact after it landed, while the plan loads
  it, descends the same way until it lands again (``reland_load``);
* **ankle CoP control with DCM feedback** (``k_cop``): each loaded foot's ankle pitch and roll
  references are integrated so that the foot's measured centre of pressure goes to its desired
  one, ``Δθ̇ = k_cop (p_d − p) − Δθ/tau_ankle`` (foot damping control, Kajita et al. 2010):
  on the elastic pad the light foot turns first, so the ankle reference sets the CoP fast. The
  desired CoP is the nominal one (from the nominal sensor forces) plus the DCM feedback
  ``k_dcm (ξ − ξ_0)`` (ξ = c + ċ/ω from the measured COM, ξ_0 from the plan at the
  footholds; ``k_dcm_single`` in single support, ``k_dcm_double`` in double), clipped
  ``cop_margin`` inside the sole: with k > 1 the divergent component of the COM decays, at the
  price of a ZMP error of k·(ξ − ξ_0). Toward the nominal CoP alone the ankle roll wound up to
  65 mrad in one single support and the body fell sideways;
* **foot force difference control** (``k_fdc``, off by default: measured no gain) — in double
  support the held feet move apart along their normals so that the difference of their loads
  follows the nominal share (Kajita et al. 2010);
* the pelvis is upright in the world with its planned yaw; a start pose other than the
  nominal one (the robot standing perpendicular to a slope) is blended into it with
  ``tau_start``.

P1 tracks q_ref (eq. 3 with q_ref in place of q0); q̇_ref = q̇0 + d/dt (q_ref − q0)
low-passed with ``qd_filter``, q̈_ref = q̈0 plus, on the swing leg from shortly after its
lift-off (``swing_qdd``), d/dt of that low-passed rate (the derivatives of q_ref itself, once
and twice, were measured worse: the flat walk fell at 5.4 s; the second derivative on every
leg jumps where a foot is latched).

The controller sees only :class:`~bipedrl.state.State` (the
sole sensors, the joints, the base) and its own model; the ground is unknown to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from bipedrl.balance.support import DebouncedContact
from bipedrl.control.qref import SensedContactConfig, ground_plane
from bipedrl.gait.ik import hip_offsets, leg_ik
from bipedrl.jit import kernel
from bipedrl.model.dynamics import RobotModel
from bipedrl.robot.frames import quat_to_matrix
from bipedrl.robot.joints import LEG_SLICES
from bipedrl.state import Reference, State

ANKLE_PITCH = (4, 10)
ANKLE_ROLL = (5, 11)


@dataclass
class StabilizerConfig(SensedContactConfig):
    """Settings of the footholds q_ref (:mod:`bipedrl.control.stabilizer`; the contact
    thresholds, pad estimate, LIPM height and late descent are the shared
    :class:`~bipedrl.control.qref.SensedContactConfig`). Units SI."""

    k_cop: list[float] = field(default_factory=lambda: [1.0, 8.0])
    """Ankle CoP control gains [x → ankle pitch, y → ankle roll], rad/(m·s) (0 = off). The
    pad turns ≈ 10 m of CoP per rad of foot pitch and ≈ 2.3 m per rad of roll: both loops
    then settle in ≈ 50 ms, slower than P1 (ω_n = 20 rad/s)."""
    k_dcm_single: float = 2.0
    """DCM feedback gain on the desired CoP in single support, 1."""
    k_dcm_double: float = 2.0
    """DCM feedback gain on the desired CoP of each foot in double support, 1."""
    cop_margin: float = 0.015
    """The desired CoP is clipped this far inside the sole's sensor rectangle, m."""
    ankle_max: float = 0.1
    """Bound on each ankle correction, rad."""
    tau_ankle: float = 2.0
    """Leak of the ankle correction of a loaded foot, s."""
    tau_ankle_swing: float = 0.1
    """Leak of the ankle correction of an unloaded foot, s."""
    tau_foothold: float = 0.05
    """Low-pass of the foothold offset that shifts the nominal motion, s."""
    tau_sole: float = 0.02
    """Low-pass of the measured support sole the swing path is placed on, s."""
    tau_ground: float = 0.05
    """Low-pass of the ground orientation estimated under each loaded held foot, s."""
    tau_start: float = 0.8
    """Time constant with which the start pose blends into the nominal pelvis pose, s."""
    pad_feedforward: bool = True
    """Lower each held foot by its pad's deflection under the nominal load."""
    swing_from_measured: bool = True
    """Solve the swing leg from the measured pelvis orientation (else the pelvis target's)."""
    swing_position_measured: bool = False
    """... and from the measured pelvis position (else the pelvis target's)."""
    swing_pelvis_tau: float = 0.05
    """The swing leg hangs from the pelvis target moved by the low-passed pelvis position error
    (measured − target, this time constant, s; 0 = the pelvis target alone): the slow error
    (the body ≈ 2 mm off its target) put the swing foot that much off its aim — 26–44 ms early
    landings on the 3° downhill — while the measured position itself fed the pads' vertical
    mode back. Frozen while a late foot descends (a body sinking toward a pit drove the foot
    down faster than ``descent_speed``: 3.5 kN at the 2 cm pit). With it (and the walk's
    0.05 m/s touch-down) the hybrid 10-step walk stands on 30 of 45 slope cells × seeds
    (the ``robust_slopes`` sweep, |γ1| ≤ 3°, |γ2| ≤ 2°, seeds 0–2), against 19 without
    (README, Results)."""
    ground_estimate: bool = False
    """Re-estimate the ground under each loaded held foot from its corners and deflections
    (else the ground orientation is the one latched at t = 0 and carried from foot to foot)."""
    k_fdc: float = 0.0
    """Foot force difference control (Kajita et al. 2010) in double support, m/(N·s): the held
    feet move apart along their normals by Δz, Δż = k_fdc (ΔF_d − ΔF) − Δz / ``tau_fdc``, with
    ΔF = F_left − F_right measured and ΔF_d its nominal share of the measured total (the
    left foot goes down by Δz / 2, the right up); 0 = off."""
    tau_fdc: float = 1.0
    """Leak of Δz, s (with a foot unloaded Δz leaks with ``tau_ankle_swing``)."""
    qd_filter: float = 0.002
    """Low-pass of d/dt (q_ref − q0) in q̇_ref, s (10 ms: the flat walk had 33 / 20 mm of ZMP
    error against 19 / 12 mm)."""
    swing_qdd: bool = True
    """Feed the swing leg's q̈ of its modification forward: q̈_ref = q̈0 + d/dt of the
    (low-passed) d/dt (q_ref − q0) on the leg whose foot is in the air, ``swing_qdd_settle``
    after its lift-off and outside a late descent (else q̈0 alone). On a slope the swing path in
    the support sole's frame is the flat plan's turned by the slope, and P1 at ω_n tracks a
    missing acceleration a with an error a / ω_n² (the sole ran 0.4 → 1.4 mm below its aim and
    the 3° downhill feet landed 26–44 ms early). Measured (hybrid 10-step walks, README): the
    slope cells |γ1| ≤ 3°, |γ2| ≤ 2° × seeds 0–2 walk 45 of 45 against 30 without, every
    touch-down within −10 … +4 ms of the plan; the flat walk's ZMP error 12.6 / 7.7 mm against
    18.3 / 10.7."""
    swing_qdd_filter: float = 0.002
    """Low-pass of that second derivative, s (5 ms: 44 of 45 cells, the flat walk's landing
    peak twice as high; 10–20 ms: the walks fell, the lag)."""
    swing_qdd_settle: float = 0.03
    """Time after a lift-off before the swing leg's q̈ feed-forward starts, s (the references
    jump at the held / swing switch)."""
    hold_load: float = 0.0
    """A foot that the plan has in double support with a nominal load above this (N), not
    falling (not unloading for its lift-off), and landed since its last swing, is held where
    it landed even while its sensed contact drops (0 = off, the default; ``reland_load`` sends
    such a foot down instead). A probe (100 N, hybrid): the pushed, 5 kg and 10 kg flat walks
    stand, but 9 of the 15 walks on the 5° downhill fall (a foot bouncing at its landing is held
    at the pad surface where it first touched)."""
    reland_load: float = 100.0
    """A foot that lost its sensed contact after it landed, while the plan has it in double
    support with a nominal load above this (N) and not unloading, descends along the ground
    normal at ``descent_speed`` until it lands again, as a late foot does (a foot that has not
    touched down keeps descending until it feels force: lipm_walking_controller). 0 = off: it
    is aimed at the ground surface like a swing foot and carries nothing — the closing step's
    foot then tapped at ≈ 50 N while the body toppled toward it (12.9 s: the walk pushed with
    10 N·s at mid-step, the 5 and 10 kg payloads). Measured with 100 N (hybrid 10-step walks,
    README): those walks stand; the slope sweep keeps 86 of 105 (the same 19 walks fall), the
    flat walk is unchanged to the bit."""
    liftoff_swing: float = 0.0
    """A foot in sensed contact whose nominal swing has begun lifts off (debounced) once its
    normal force is below this, N (0 = off: ``liftoff_force`` alone). A trailing foot that kept
    30–50 N on its heel past its nominal lift-off stayed held at its foothold and never swung
    (the frozen zero rule base on the slope walk, 3.70 s). Off in ``hybrid``: with 50 N its
    slope sweep walks 85 of 105 (86 without) and the pushed walks meet issue 13's target, but
    the 10 kg payload walk stands on 1 of 3 seeds (3 of 3 without); on in the learning
    experiments (``slope_learn``, ``slope_walk_learn``)."""
    p2_mode: str = "reference"
    """How P2's torques act (Sect. 4.4): ``reference`` — q_ref takes P2's ankle torques as
    rates of the ankle references, Δθ̇ = P̂2 / ``p2_damping`` (and the own CoP loop of
    ``k_cop`` is off: P2 is the CoP controller); ``torque`` — added to P1's torques as in
    eq. 3 + P2 (they fight P1's ankle tracking: measured to throw the walk at the first
    landing)."""
    cop_with_p2: bool = False
    """Keep the own CoP loop in single support beside an absorbed P2 (P2 then adds to it)."""
    p2_damping: list[float] = field(default_factory=lambda: [190.0, 48.0])
    """[ankle pitch, ankle roll] damping of the ``reference`` mode, N·m·s/rad: the PI
    baseline's kp = 0.5 then gives the same loop as ``k_cop`` (0.5 · m·g / 190 ≈ 2 rad/(m·s),
    0.5 · m·g / 48 ≈ 8)."""
    p3_stiffness: float = 5.0e4
    """P3 (the impact PI, eq. 11–14) in the ``reference`` mode too: its corrective force F_c
    on the landing foot becomes a displacement of that foot's held target, −F_c / this
    stiffness along the ground normal (N/m); 0 = P3's torques are added to P1's."""
    p2_in_double: bool = False
    """P2 acts through double support too (:class:`~bipedrl.control.p2_gate.GatedCompensator`)."""
    zmp_to_p2: bool = True
    """P2 regulates the ZMP to the desired p_d (with the DCM feedback) instead of 0_zmp."""

    def __post_init__(self) -> None:
        super().__post_init__()  # com_height, pad estimate, contact thresholds, debounce
        for key in ("tau_ankle", "tau_ankle_swing", "tau_foothold", "tau_sole", "tau_start",
                    "tau_ground", "qd_filter", "swing_qdd_filter"):
            if not getattr(self, key) > 0:
                raise ValueError(f"StabilizerConfig.{key} must be > 0, got {getattr(self, key)}")
        if not self.reland_load >= 0.0:
            raise ValueError(f"StabilizerConfig.reland_load must be >= 0 N, got "
                             f"{self.reland_load}")
        if not self.liftoff_swing >= 0.0:
            raise ValueError(f"StabilizerConfig.liftoff_swing must be >= 0 N, got "
                             f"{self.liftoff_swing}")
        if not self.hold_load >= 0.0:
            raise ValueError(f"StabilizerConfig.hold_load must be >= 0 N, got {self.hold_load}")
        if not self.swing_qdd_settle >= 0.0:
            raise ValueError(f"StabilizerConfig.swing_qdd_settle must be >= 0, got "
                             f"{self.swing_qdd_settle}")
        if len(self.k_cop) != 2:
            raise ValueError(f"StabilizerConfig.k_cop must have 2 gains [x, y], got {self.k_cop}")


def centre_of_pressure(F: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(2,) centre of pressure of corner forces F (4,) N at corner points P (4, ≥2), m."""
    return (F[:, None] * P[:, :2]).sum(axis=0) / F.sum()


def tilt(R: np.ndarray) -> tuple[float, float]:
    """(roll about x, pitch about y) of a rotation matrix (Z-Y-X angles), rad."""
    return math.atan2(R[2, 1], R[2, 2]), -math.asin(max(-1.0, min(1.0, R[2, 0])))


def leg_angles(params, hip: np.ndarray, R_pelvis: np.ndarray, p_pelvis: np.ndarray,
               ankle: np.ndarray, R_foot: np.ndarray) -> np.ndarray:
    """(6,) leg joint angles placing the foot frame (ankle-roll axis) at ``ankle`` with the
    orientation ``R_foot`` (world) under a pelvis at (``p_pelvis``, ``R_pelvis``): the analytic
    IK of the foot parallel to the pelvis, then the foot's tilt relative to the pelvis added at
    the ankle pitch and roll (the position exact, the orientation first order in the tilt and
    the hip roll: tested against the forward kinematics)."""
    foot = R_pelvis.T @ (ankle - p_pelvis)
    roll, pitch = tilt(R_pelvis.T @ R_foot)
    # the ankle pitch axis sits L3 above the foot frame (the ankle link): turning it by
    # ``pitch`` swings the foot frame by (R_y(pitch) − I) [0, 0, −L3] in the hip-roll frame,
    # so the parallel-foot IK is aimed that much the other way (two passes: hip roll moves)
    link = np.array([0.0, 0.0, -params.links["ankle"].length])
    cp, sp = math.cos(pitch), math.sin(pitch)
    swing = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]]) @ link - link
    target = foot
    for _ in range(2):
        q = leg_ik(params, hip[None], target[None])[0]
        c, s = math.cos(q[0]), math.sin(q[0])
        target = foot - np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ swing
    q = leg_ik(params, hip[None], target[None])[0]
    q[4] += pitch
    q[5] += roll
    return q


@kernel
def _ik(hx, hy, hz, fx, fy, fz, L1, L2, L3, out):  # pragma: no cover - compiled
    """:func:`~bipedrl.gait.ik.leg_ik` of one leg into ``out`` (6,); False if unreachable."""
    dx, dy, dz = fx - hx, fy - hy, fz - hz
    w = -math.hypot(dy, dz)
    hr = math.atan2(dy, -dz)
    az = w + L3
    r2 = dx * dx + az * az
    c_kn = (r2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    if c_kn > 1.0 + 1e-12:
        return False
    kn = math.acos(min(1.0, max(-1.0, c_kn)))
    hp = math.atan2(-dx, -az) - math.atan2(L2 * math.sin(kn), L1 + L2 * math.cos(kn))
    out[0], out[1], out[2], out[3], out[4], out[5] = hr, 0.0, hp, kn, -(hp + kn), -hr
    return True


@kernel
def _leg_kernel(hip, R_p, p_p, ankle, R_f, L1, L2, L3, out):  # pragma: no cover - compiled
    """:func:`leg_angles` into ``out`` (6,) in one compiled pass; False if unreachable."""
    foot = np.empty(3)
    for r in range(3):
        foot[r] = R_p[0, r] * (ankle[0] - p_p[0]) + R_p[1, r] * (ankle[1] - p_p[1]) \
            + R_p[2, r] * (ankle[2] - p_p[2])
    # R_rel = R_pᵀ R_f: row 2 only (the tilt)
    r20 = R_p[0, 2] * R_f[0, 0] + R_p[1, 2] * R_f[1, 0] + R_p[2, 2] * R_f[2, 0]
    r21 = R_p[0, 2] * R_f[0, 1] + R_p[1, 2] * R_f[1, 1] + R_p[2, 2] * R_f[2, 1]
    r22 = R_p[0, 2] * R_f[0, 2] + R_p[1, 2] * R_f[1, 2] + R_p[2, 2] * R_f[2, 2]
    roll = math.atan2(r21, r22)
    pitch = -math.asin(min(1.0, max(-1.0, r20)))
    # swing of the foot frame by the pitch at the ankle: (R_y(pitch) − I) [0, 0, −L3]
    sx, sz = -L3 * math.sin(pitch), -L3 * math.cos(pitch) + L3
    tx, ty, tz = foot[0], foot[1], foot[2]
    for _ in range(2):
        if not _ik(hip[0], hip[1], hip[2], tx, ty, tz, L1, L2, L3, out):
            return False
        c, s = math.cos(out[0]), math.sin(out[0])
        tx, ty, tz = foot[0] - sx, foot[1] + s * sz, foot[2] - c * sz
    if not _ik(hip[0], hip[1], hip[2], tx, ty, tz, L1, L2, L3, out):
        return False
    out[4] += pitch
    out[5] += roll
    return True


def _quat_matrix(q) -> np.ndarray:
    """(3, 3) rotation of a quaternion (x, y, z, w), by Pinocchio (one C++ call)."""
    return pin.Quaternion(float(q[3]), float(q[0]), float(q[1]), float(q[2])).toRotationMatrix()


class FootholdStabilizer:
    """q_ref each control step (module docstring). Call :meth:`reference` after
    ``model.update(state)`` of this step."""

    def __init__(self, model: RobotModel, gait, cfg: StabilizerConfig, dt: float):
        self.m = model
        self.gait = gait
        self.cfg = cfg
        self.dt = dt
        self.params = model.params
        self.hips = hip_offsets(model.params)  # (2, 3) in the pelvis frame
        self.ankle_h = model.params.geometry.ankle_height
        self.omega = math.sqrt(9.81 / cfg.com_height)
        self._data = model.model.createData()  # the measured COM
        links = model.params.links
        self._L = (links["thigh"].length, links["shin"].length, links["ankle"].length)
        self._leg = np.zeros(6)
        # the plan's rotations, once: pelvis (N, 3, 3) and soles (N, 2, 3, 3)
        self._R_base = quat_to_matrix(np.asarray(gait.base_quat, float))
        self._R_feet = quat_to_matrix(np.asarray(gait.foot_quat, float))
        # the nominal swing foot: 0 left, 1 right, -1 none, per sample
        sup = np.asarray(gait.support).astype(str)
        self._swing_nom = np.where(sup == "left", 1, np.where(sup == "right", 0, -1))
        # the nominal load of each foot, per sample (N, 2), N (numpy's sum of each sole's four
        # sensors: the same sums as gait.sole_forces0[k].sum(axis=1), taken once)
        self._F0_sum = np.asarray(gait.sole_forces0, float).sum(axis=2)
        self.p2_weight = 1.0  # P2 is not faded by the phase here (GatedCompensator's interface)
        self.p2_on = False  # set by the controller when a P2 is in the mix
        self._phase = DebouncedContact(cfg.touchdown_force, cfg.liftoff_force, cfg.debounce)
        self.compiled = True
        """Every step after the first in one compiled pass (False: the numpy step)."""
        self._settings_of: StabilizerConfig | None = None  # the config the arrays below are of
        self._settings = np.zeros(28)
        self._flags = np.zeros(5, dtype=np.bool_)
        self._k_cop = np.zeros(2)
        self._no_gains = np.zeros(2)
        self.reset_episode()

    @property
    def contact(self) -> np.ndarray:
        """(2,) debounced contact of [left, right] (the detector's own array)."""
        return self._phase.contact

    def reset_episode(self) -> None:
        self._phase.reset()
        self.hold_p: np.ndarray | None = None  # (2, 3) held soles, world
        self.hold_R = np.tile(np.eye(3), (2, 1, 1))
        self.hold_delta = np.zeros(2)  # pad deflection at the latch, m
        self.sole_f = np.zeros((2, 3))  # low-passed measured soles
        self.offset = np.zeros(3)  # foothold offset of the nominal motion, m
        self._late_on = np.zeros(2, dtype=np.bool_)  # the foot is in a late descent
        self._late_p = np.zeros((2, 3))  # where its late descent started, world
        self.descent = np.zeros(2)
        # it left the ground since it landed (its nominal swing started, or ``reland_load``):
        # past the nominal swing it descends until it lands
        self._swung = np.zeros(2, dtype=np.bool_)
        self.ankle = np.zeros((2, 2))  # [pitch, roll] corrections of each ankle, rad
        self.xi_err = np.zeros(2)
        self.p3_dz = np.zeros(2)  # P3's displacement of each held foot along the normal, m
        self.fdc = 0.0  # Δz of the foot force difference control, m
        self.pelvis_err: np.ndarray | None = None  # low-passed pelvis position error, m
        self.p_d = np.zeros(2)  # desired ZMP (for P2), m
        self.zmp0 = np.zeros(2)  # nominal ZMP at the footholds, m
        self._start: tuple[np.ndarray, np.ndarray] | None = None  # start pose − nominal
        self._mod_prev: np.ndarray | None = None
        self._qd_mod = np.zeros(18)
        self._qd_mod_prev = np.zeros(18)
        self._qdd_mod = np.zeros(18)
        self._swing_age = np.zeros(2, dtype=np.int64)  # control steps each foot is in the air

    # --- sensing ------------------------------------------------------------------------
    def soles(self) -> tuple[np.ndarray, np.ndarray]:
        """((2, 3) sole origins, (2, 3, 3) orientations) of the measured feet, world."""
        R = self.m.foot_rot
        return self.m.foot_pos - self.ankle_h * R[:, :, 2], R

    def _deflection(self, forces: np.ndarray) -> float:
        """Mean static deflection of a sole's four pads, m: the law of
        :func:`~bipedrl.control.qref.pad_deflection` in scalars (it runs 3 times a step)."""
        k, t = self.cfg.pad_k, self.cfg.pad_thickness
        d = 0.0
        for f in forces:
            f = max(float(f), 0.0)
            d += f / (k + f / t)
        return d / len(forces)

    def _contacts(self, state: State, k: int, p: np.ndarray, R: np.ndarray) -> None:
        """Debounced touch-down / lift-off from the sole forces; a foot is latched where it
        touched down."""
        fz = state.foot_normal_force()
        lo = self.cfg.liftoff_swing
        for i in (0, 1):  # foot by foot: a latch reads the other foot's contact as it is then
            f = fz[i]
            if lo > 0.0 and self.contact[i] and self._swing_nom[k] == i and f < lo:
                f = 0.0  # in its nominal swing: it lifts off below liftoff_swing
            if self._phase.update_foot(i, f) and self.contact[i]:
                self._latch(i, state, p, R)
                self._late_on[i] = False
                self._swung[i] = False

    def _latch(self, i: int, state: State, p: np.ndarray, R: np.ndarray) -> None:
        assert self.hold_p is not None
        self.hold_p[i] = p[i]
        # the ground's orientation: the other foot's, where it stands (a foot is not yet flat
        # when it is latched, 3 ms after first contact), else the measured
        self.hold_R[i] = self.hold_R[1 - i] if self.contact[1 - i] else R[i]
        self.hold_delta[i] = self._deflection(state.sole_forces[i])

    def _ground(self, state: State, first: bool) -> None:
        """The ground's orientation under each held foot with all four corners loaded: the
        plane through its corners pushed back out of the pad by their measured deflection
        (:func:`~bipedrl.control.qref.ground_plane`), low-passed with ``tau_ground``. The
        sole's own orientation is off by the pad's tilt under an off-centre load (≈ 4 mrad on
        the slope: the swing foot then landed 35 ms late and the trailing foot scuffed the
        ground at lift-off)."""
        c = self.cfg
        a = 1.0 if first else min(1.0, self.dt / c.tau_ground)
        for i in (0, 1):
            F = state.sole_forces[i]
            if not (self.contact[i] and np.all(F > 5.0)):
                continue
            R = self.hold_R[i]
            n, _ = ground_plane(state.corner_points[i], F, R[:, 2], c.pad_k, c.pad_thickness)
            n = R[:, 2] + a * (n - R[:, 2])
            n /= np.linalg.norm(n)
            x = R[:, 0] - (R[:, 0] @ n) * n
            x /= np.linalg.norm(x)
            self.hold_R[i] = np.column_stack([x, np.cross(n, x), n])

    def _ground_z(self, i: int, xy: np.ndarray) -> float:
        """Height at ``xy`` of the plane of held foot i (through its held sole, normal the held
        sole's z), m (the plan's ground is z = 0)."""
        assert self.hold_p is not None
        p, n = self.hold_p[i], self.hold_R[i][:, 2]
        return float(p[2] - (n[0] * (xy[0] - p[0]) + n[1] * (xy[1] - p[1])) / n[2])

    def _measured_dcm(self) -> np.ndarray:
        pin.centerOfMass(self.m.model, self._data, self.m.q_pin, self.m.v_pin, False)
        return self._data.com[0][:2] + self._data.vcom[0][:2] / self.omega

    # --- the step -----------------------------------------------------------------------
    def reference(self, state: State, ref: Reference) -> Reference:
        c, g, dt = self.cfg, self.gait, self.dt
        n = len(g.t)
        k = min(int(round(state.t / dt)), n - 1)
        kk = min(k, n - 2)
        first = self.hold_p is None
        if not (first or not self.compiled or self._mod_prev is None
                or (self.pelvis_err is None and c.swing_pelvis_tau > 0.0)):
            # every step after a (re)start compiled: the soles and contacts below
            # (:func:`_contacts_kernel`), the step and the swing feed-forward in one pass; in
            # two when the ground estimate or the force difference control runs between them
            if self._settings_of is not c:  # the settings as the kernels read them
                self._kernel_settings(c)
            sense = not (c.ground_estimate or c.k_fdc > 0.0)
            if not sense:
                _contacts_kernel(k, self.m.foot_pos, self.m.foot_rot, state.sole_forces,
                                 self._swing_nom, self._F0_sum, self._phase.contact,
                                 self._phase._count, self.sole_f, self.hold_p, self.hold_R,
                                 self.hold_delta, self._late_on, self._swung, self._settings)
                if c.ground_estimate:
                    self._ground(state, first)
                if c.k_fdc > 0.0:
                    self._force_difference(state, k)
            return self._step_compiled(state, ref, k, kk, sense)
        p_meas, R_meas = self.soles()
        if first:  # the contacts as the sensors say (the half-step starts in single support)
            self._phase.reset(state.foot_normal_force() > c.touchdown_force)
            self.hold_p = p_meas.copy()
            self.hold_R = R_meas.copy()
            self.hold_delta = np.array([self._deflection(state.sole_forces[i]) for i in (0, 1)])
            self.sole_f = p_meas.copy()
        assert self.hold_p is not None
        self.sole_f += (dt / c.tau_sole) * (p_meas - self.sole_f)
        self._contacts(state, k, p_meas, R_meas)
        if c.reland_load > 0.0:
            self._reland(k)
        if c.ground_estimate:
            self._ground(state, first)
        r = self._step_numpy(state, ref, k, kk, first)  # (re)starts, or compiled = False
        if c.swing_qdd:
            self._swing_feedforward(r, first, int(self._swing_nom[k]))
        return r

    def _swing_feedforward(self, r: Reference, first: bool, swing_nom: int) -> None:
        """``swing_qdd``: the swing leg's q̈_ref gets d/dt of the low-passed d/dt (q_ref − q0):
        the leg whose foot is in the air *and* in its nominal swing (``swing_nom``: 0 left,
        1 right, -1 none; a foot that lost its contact while standing on a 3° lateral slope
        took the feed-forward and struck at 1.7 kN)."""
        c, dt = self.cfg, self.dt
        beta = dt / (c.swing_qdd_filter + dt)
        if self.compiled:  # the three lines below in one compiled pass, bit for bit
            _qdd_kernel(self._qd_mod, self._qd_mod_prev, self._qdd_mod, beta, dt, first)
        else:
            raw = np.zeros(18) if first else (self._qd_mod - self._qd_mod_prev) / dt
            self._qd_mod_prev[:] = self._qd_mod
            self._qdd_mod += beta * (raw - self._qdd_mod)
        settle = int(round(c.swing_qdd_settle / dt))
        qdd = None
        for i in (0, 1):
            self._swing_age[i] = 0 if self.contact[i] else self._swing_age[i] + 1
            if self._swing_age[i] > settle and not self._late_on[i] and swing_nom == i:
                if qdd is None:
                    qdd = np.array(r.ddq0, float)
                qdd[LEG_SLICES[i]] += self._qdd_mod[LEG_SLICES[i]]
        if qdd is not None:
            r.ddq0 = qdd

    def _reland(self, k: int) -> None:
        """``reland_load``: a foot the plan loads in double support (nominal load above it, not
        falling) that has lost its contact since it landed is sent back down: marked as past its
        swing, so this step's target is a descent along the ground normal until it lands (and is
        latched there)."""
        loads = self._plan_loads(k, self.cfg.reland_load)
        if loads is not None:
            self._swung |= loads & ~self.contact

    def _plan_loads(self, k: int, load: float) -> np.ndarray | None:
        """(2,) the feet the plan loads at sample k: in its double support, with a nominal load
        above ``load`` (N) and not falling (not unloading for a lift-off), and landed since
        their last swing (a late foot that has not touched down would be held at the foothold
        it lifted from, or sent down a second time); None outside the plan's double support."""
        if self._swing_nom[k] != -1:
            return None
        F0, F0_prev = self._F0_sum[k], self._F0_sum[max(k - 1, 0)]
        return (F0 > load) & (F0 >= F0_prev) & ~self._swung

    def _held(self, k: int) -> np.ndarray:
        """(2,) the feet whose legs take the held foot's target this step: those in contact,
        and (``hold_load``) those the plan loads (:meth:`_plan_loads`)."""
        loads = self._plan_loads(k, self.cfg.hold_load) if self.cfg.hold_load > 0.0 else None
        return self.contact if loads is None else self.contact | loads

    def _step_compiled(self, state: State, ref: Reference, k: int, kk: int,
                       sense: bool) -> Reference:
        """:meth:`_step_numpy` after the first step and the swing feed-forward
        (:meth:`_swing_feedforward`), with ``sense`` the soles and contacts before them
        (:func:`_contacts_kernel`), in one compiled pass (:func:`_footholds_kernel`: the same
        arithmetic in the same order, the small matrix products by the same BLAS as numpy's —
        bit for bit the numpy step, tested). Called with the kernel settings of ``cfg``."""
        c = self.cfg
        assert self._start is not None and self.hold_p is not None
        # the own CoP loop is off in single support while P2 is absorbed (:meth:`_cop_gains`)
        own_off = self.p2_on and self.absorbs_p2 and not c.cop_with_p2
        a = math.exp(-state.t / c.tau_start)
        # the measured COM from the forward kinematics of (q, v) that this step's model update
        # left in its data (the same numbers as centerOfMass(q, v) on our own data, without
        # a second forward pass)
        m = self.m
        com = pin.centerOfMass(m.model, m.data, pin.KinematicLevel.VELOCITY, False)
        q0 = np.asarray(ref.q0, float)
        q, qd, qdd = q0.copy(), np.empty(18), np.empty(18)
        self.xi_err, self.zmp0, self.p_d = np.empty(2), np.empty(2), np.empty(2)
        assert self._mod_prev is not None
        pe = self.pelvis_err if self.pelvis_err is not None else np.zeros(3)
        g = self.gait
        ddq0 = np.asarray(ref.ddq0, float)
        swing_ff = _footholds_kernel(
            sense, m.foot_pos, m.foot_rot, self._phase._count, k, kk, g.foot_pos,
            g.left_weight, g.base_pos, g.com, g.zmp_model, self._R_feet, self._swing_nom,
            g.sole_forces0, self._F0_sum, state.base_pos, state.base_quat, self._R_base, a,
            self._start[0], self._start[1], com, m.vcom, state.sole_forces,
            state.corner_points, self.contact, self.hold_p, self.hold_R, self.hold_delta,
            self.sole_f, self.offset, pe, self._late_on, self._late_p, self.descent,
            self._swung, self.ankle, self.p3_dz, self.fdc, self._mod_prev, self._qd_mod,
            self._qd_mod_prev, self._qdd_mod, self._swing_age, self.hips, self._settings,
            self._flags, own_off, self._k_cop, self._no_gains, q0, np.asarray(ref.dq0, float),
            ddq0, q, qd, qdd, self.xi_err, self.zmp0, self.p_d)
        return Reference(q0=q, dq0=qd, ddq0=qdd if swing_ff else ref.ddq0, zmp0=self.zmp0,
                         sole_forces0=ref.sole_forces0, support=ref.support,
                         F0_landing=ref.F0_landing)

    def _kernel_settings(self, c: StabilizerConfig) -> None:
        """The settings as :func:`_contacts_kernel` and :func:`_footholds_kernel` read them,
        from ``c`` (the config may be replaced between steps: rebuilt when it is; the contact
        thresholds are the detector's, set at construction)."""
        self._settings_of = c
        dt, ph = self.dt, self._phase
        self._settings = np.array([
            dt, self.omega, c.tau_foothold, c.swing_pelvis_tau, c.pad_k, c.pad_thickness,
            self.ankle_h, c.descent_speed, c.qd_filter, *self._L, c.cop_margin,
            c.touchdown_force, c.tau_ankle, c.tau_ankle_swing, c.ankle_max,
            dt / c.tau_sole, ph.on, ph.off, ph.debounce, c.liftoff_swing, c.reland_load,
            c.hold_load, dt / (c.swing_qdd_filter + dt), int(round(c.swing_qdd_settle / dt)),
            c.k_dcm_single, c.k_dcm_double], float)
        self._flags = np.array([c.pad_feedforward, c.swing_from_measured,
                                c.swing_position_measured, c.swing_pelvis_tau > 0.0,
                                c.swing_qdd])
        self._k_cop = np.asarray(c.k_cop, float)
        self._no_gains = np.zeros(2)

    def _step_numpy(self, state: State, ref: Reference, k: int, kk: int,
                    first: bool) -> Reference:
        """The step after the contacts in numpy: the readable form (and the first step, which
        also takes the start pose); :meth:`_step_compiled` is the same step compiled."""
        c, g, dt = self.cfg, self.gait, self.dt
        assert self.hold_p is not None
        fp = g.foot_pos[k]  # (2, 3) nominal soles (flat ground)
        # the nominal motion follows the held feet (by the nominal share of the load)
        if self.contact.all():
            wl = float(g.left_weight[k])
            w = np.array([wl, 1.0 - wl])
        else:
            w = np.array([1.0, 0.0]) if self.contact[0] else np.array([0.0, 1.0])
        target = w @ (self.hold_p - fp)
        # height: the ground under the pelvis (each held foot's plane, by the same share), so
        # that on a slope the body rises with the ground under it, not in double support only
        # (the share moved it 22 mm in 0.15 s there and the robot left the ground)
        xy = g.base_pos[k, :2] + target[:2]
        target[2] = sum(w[i] * self._ground_z(i, xy) for i in (0, 1) if w[i] > 0.0)
        if first:
            self.offset = target.copy()
        self.offset += (dt / c.tau_foothold) * (target - self.offset)
        off = self.offset
        # DCM error against the plan at the footholds (gravity-consistent: the plan's COM over
        # its ZMP, moved with the feet)
        xi0 = g.com[kk, :2] + off[:2] + (g.com[kk + 1, :2] - g.com[kk, :2]) / (dt * self.omega)
        self.xi_err = self._measured_dcm() - xi0
        self.zmp0 = np.asarray(g.zmp_model[k], float) + off[:2]
        single = int(self.contact.sum()) == 1
        k_dcm = c.k_dcm_single if single else c.k_dcm_double
        self.p_d = self.zmp0 + k_dcm * self.xi_err
        # pelvis target: the nominal at the footholds, upright, the start pose blended in
        p_pel = g.base_pos[k] + off
        R_pel = self._R_base[k]
        if first:
            R0 = _quat_matrix(state.base_quat)
            self._start = (state.base_pos - p_pel, pin.log3(R_pel.T @ R0))
        if self._start is not None:
            a = math.exp(-state.t / c.tau_start)
            p_pel = p_pel + a * self._start[0]
            R_pel = R_pel @ pin.exp3(a * self._start[1])
        R_base = _quat_matrix(state.base_quat)
        q = np.array(ref.q0, float)
        held = self._held(k)
        p_swing = p_pel
        if c.swing_pelvis_tau > 0.0:
            e = state.base_pos - p_pel
            if self.pelvis_err is None:
                self.pelvis_err = e.copy()
            if not (self._late_on[0] or self._late_on[1]):  # frozen in a late descent
                self.pelvis_err += (dt / c.swing_pelvis_tau) * (e - self.pelvis_err)
            p_swing = p_pel + self.pelvis_err
        if c.k_fdc > 0.0:
            self._force_difference(state, k)
        for i in (0, 1):
            if held[i]:
                p_t, R_t = self.hold_p[i].copy(), self.hold_R[i]
                n_i = R_t[:, 2]
                if c.pad_feedforward:  # lowered by the pad's sink under the nominal load
                    p_t -= (self._deflection(g.sole_forces0[k, i]) - self.hold_delta[i]) * n_i
                p_t += self.p3_dz[i] * n_i  # P3 (eq. 11–14) as a displacement
                p_t -= (0.5 - i) * self.fdc * n_i  # force difference: left down by Δz / 2
                p_pelvis, R_pelvis = p_pel, R_pel
            else:
                p_t, R_t = self._swing_target(i, k, state)
                p_pelvis, R_pelvis = ((state.base_pos if c.swing_position_measured else p_swing,
                                       R_base) if c.swing_from_measured else (p_swing, R_pel))
            ankle = p_t + self.ankle_h * R_t[:, 2]
            if _leg_kernel(self.hips[i], R_pelvis, np.asarray(p_pelvis, float), ankle, R_t,
                           self._L[0], self._L[1], self._L[2], self._leg):
                q[LEG_SLICES[i]] = self._leg
            # (unreachable: the leg stays on its nominal angles this step)
        self._cop_control(state, k, single)
        q[list(ANKLE_PITCH)] += self.ankle[:, 0]
        q[list(ANKLE_ROLL)] += self.ankle[:, 1]
        # q̇_ref = q̇0 + d/dt (q_ref − q0), low-passed with qd_filter (2 ms: with 10 ms the lag
        # let the plan's joint rates through at the end of a swing); q̈_ref = q̈0
        mod = q - ref.q0
        qd = np.array(ref.dq0, float)
        if self._mod_prev is not None:
            beta = dt / (c.qd_filter + dt)
            self._qd_mod += beta * ((mod - self._mod_prev) / dt - self._qd_mod)
        self._mod_prev = mod
        qd += self._qd_mod
        qdd = ref.ddq0
        return Reference(q0=q, dq0=qd, ddq0=qdd, zmp0=self.zmp0,
                         sole_forces0=ref.sole_forces0, support=ref.support,
                         F0_landing=ref.F0_landing)

    def _force_difference(self, state: State, k: int) -> None:
        """Δz of the foot force difference control (``k_fdc``), this step."""
        c = self.cfg
        fz = state.foot_normal_force()
        if self.contact.all() and fz.min() > c.liftoff_force:
            F0 = self._F0_sum[k]
            share = (F0[0] - F0[1]) / max(F0.sum(), 1.0)
            e = share * (fz[0] + fz[1]) - (fz[0] - fz[1])
            self.fdc += self.dt * (c.k_fdc * e - self.fdc / c.tau_fdc)
        else:
            self.fdc -= self.dt * self.fdc / c.tau_ankle_swing

    def _swing_target(self, i: int, k: int, state: State) -> tuple[np.ndarray, np.ndarray]:
        """The swing sole's pose: its nominal path relative to the support sole, in the ground
        frame of the support foot, on the ground surface (the support sole raised by its pad
        deflection); past its nominal swing a descent along the ground normal."""
        g, c = self.gait, self.cfg
        j = 1 - i
        Rg = self.hold_R[j]  # the support sole lies on the ground
        fp = g.foot_pos[k]
        Rj = self._R_feet[k, j]
        rel = Rj.T @ (fp[i] - fp[j])  # in the nominal support sole's frame
        R_rel = Rj.T @ self._R_feet[k, i]
        ground = self.sole_f[j] + self._deflection(state.sole_forces[j]) * Rg[:, 2]
        p = ground + Rg @ rel
        R = Rg @ R_rel
        if self._swing_nom[k] == i:
            self._swung[i] = True
        elif self._swung[i]:  # its nominal swing is over: descend until it lands
            if not self._late_on[i]:
                self._late_on[i] = True
                self._late_p[i] = p
                self.descent[i] = 0.0
            self.descent[i] += c.descent_speed * self.dt
            p = self._late_p[i] - self.descent[i] * Rg[:, 2]
        return p, R

    @property
    def absorbs_p3(self) -> bool:
        """P3's correction becomes a displacement of the landing foot's target."""
        return self.cfg.p3_stiffness > 0.0

    def absorb_p3(self, foot: int, F_c: np.ndarray) -> None:
        """P3's corrective wrench F_c (6,) on ``foot`` (−1: none) as the landing foot's target
        displacement −F_c,n / ``p3_stiffness`` along the ground normal (next step's q_ref)."""
        self.p3_dz[:] = 0.0
        if foot >= 0:
            n = self.hold_R[foot][:, 2]
            self.p3_dz[foot] = -float(n @ F_c[:3]) / self.cfg.p3_stiffness

    @property
    def absorbs_p2(self) -> bool:
        """P2's torques become ankle-reference rates (``p2_mode=reference``)."""
        return self.cfg.p2_mode == "reference"

    def absorb(self, tau_p2: np.ndarray) -> None:
        """Take P2's torques (18,) N·m as rates of the ankle references (next step's q_ref)."""
        if bool(self.contact[0]) == bool(self.contact[1]):  # single support only: double
            return  # support is the own loop's (the gate holds P2's torque there: it would drift)
        d_pitch, d_roll = self.cfg.p2_damping
        dt, a = self.dt, self.ankle
        t = tau_p2.tolist()  # (python floats: the same products as numpy's, cheaper to read)
        (p0, r0), (p1, r1) = a.tolist()
        a[0, 0] = p0 + dt * t[ANKLE_PITCH[0]] / d_pitch
        a[0, 1] = r0 + dt * t[ANKLE_ROLL[0]] / d_roll
        a[1, 0] = p1 + dt * t[ANKLE_PITCH[1]] / d_pitch
        a[1, 1] = r1 + dt * t[ANKLE_ROLL[1]] / d_roll

    def _cop_gains(self, single: bool) -> tuple[np.ndarray, float]:
        """(k_cop (2,), k_dcm) of this step: the own loop is off in single support while P2
        is absorbed (unless ``cop_with_p2``)."""
        c = self.cfg
        if self._settings_of is not c:  # the gain arrays with the kernel's settings
            self._kernel_settings(c)
        own_off = self.p2_on and self.absorbs_p2 and single and not c.cop_with_p2
        return (self._no_gains if own_off else self._k_cop,
                c.k_dcm_single if single else c.k_dcm_double)

    def _cop_control(self, state: State, k: int, single: bool) -> None:
        """Integrate the ankle corrections toward the desired CoP of each loaded foot (the own
        loop, off while P2 is absorbed), with their leaks and bounds (compiled:
        :func:`_cop_kernel`; the same law in numpy: :meth:`_cop_control_reference`)."""
        c = self.cfg
        gains, k_dcm = self._cop_gains(single)
        _cop_kernel(state.sole_forces, state.corner_points, self.gait.sole_forces0[k],
                    self.contact, self.xi_err, gains, k_dcm, c.cop_margin, c.touchdown_force,
                    self.dt, c.tau_ankle, c.tau_ankle_swing, c.ankle_max, self.ankle)

    def _cop_control_reference(self, state: State, k: int, single: bool) -> None:
        """:meth:`_cop_control` in numpy (the readable form; a test checks the two agree)."""
        c, dt = self.cfg, self.dt
        gains, k_dcm = self._cop_gains(single)
        for i in (0, 1):
            F = state.sole_forces[i]
            if self.contact[i] and F.sum() > c.touchdown_force:
                P = state.corner_points[i]
                F0 = self.gait.sole_forces0[k, i]
                cop0 = centre_of_pressure(F0, P) if F0.sum() > 1.0 else P[:, :2].mean(axis=0)
                lo = P[:, :2].min(axis=0) + c.cop_margin
                hi = P[:, :2].max(axis=0) - c.cop_margin
                p_d = np.clip(cop0 + k_dcm * self.xi_err, lo, hi)
                e = p_d - centre_of_pressure(F, P)
                # x: toe down (ankle pitch +) moves the CoP forward; y: ankle roll + moves it −y
                self.ankle[i] += dt * (gains * e * np.array([1.0, -1.0])
                                       - self.ankle[i] / c.tau_ankle)
            else:
                self.ankle[i] -= dt * self.ankle[i] / c.tau_ankle_swing
        np.clip(self.ankle, -c.ankle_max, c.ankle_max, out=self.ankle)


@kernel
def _qdd_kernel(qd_mod, qd_mod_prev, qdd_mod, beta, dt, first):  # pragma: no cover - compiled
    """The swing feed-forward's filter (:meth:`FootholdStabilizer._swing_feedforward`): raw =
    d/dt of the low-passed rate, the previous rate kept, the second derivative low-passed."""
    for j in range(qd_mod.shape[0]):
        raw = 0.0 if first else (qd_mod[j] - qd_mod_prev[j]) / dt
        qd_mod_prev[j] = qd_mod[j]
        qdd_mod[j] += beta * (raw - qdd_mod[j])


@kernel
def _cop_kernel(F, P, F0, contact, xi, gains, k_dcm, margin, f_min, dt, tau, tau_swing,
                ankle_max, ankle):  # pragma: no cover - compiled
    """:meth:`FootholdStabilizer._cop_control_reference` on ``ankle`` (2, 2) in place."""
    sign = (1.0, -1.0)
    for i in range(2):
        Fs = F[i, 0] + F[i, 1] + F[i, 2] + F[i, 3]
        if contact[i] and Fs > f_min:
            F0s = F0[i, 0] + F0[i, 1] + F0[i, 2] + F0[i, 3]
            for a in range(2):
                lo, hi, c0, cm = 1e300, -1e300, 0.0, 0.0
                for j in range(4):
                    x = P[i, j, a]
                    lo, hi = min(lo, x), max(hi, x)
                    cm += F[i, j] * x
                    c0 += (F0[i, j] * x) if F0s > 1.0 else 0.25 * x
                if F0s > 1.0:
                    c0 /= F0s
                p_d = min(max(c0 + k_dcm * xi[a], lo + margin), hi - margin)
                e = p_d - cm / Fs
                ankle[i, a] += dt * (gains[a] * e * sign[a] - ankle[i, a] / tau)
        else:
            for a in range(2):
                ankle[i, a] -= dt * ankle[i, a] / tau_swing
        for a in range(2):
            ankle[i, a] = min(max(ankle[i, a], -ankle_max), ankle_max)


@kernel
def _defl(F, k, t):  # pragma: no cover - compiled
    """:meth:`FootholdStabilizer._deflection` of one sole's forces F (4,)."""
    d = 0.0
    for j in range(F.shape[0]):
        f = max(F[j], 0.0)
        d += f / (k + f / t)
    return d / F.shape[0]


_TAYLOR_3 = float(np.finfo(float).eps ** 0.25)
"""Pinocchio's ``TaylorSeriesExpansion<double>::precision<3>()``: below this angle its ``exp3``
takes the Taylor forms."""


@kernel
def _exp3(v):  # pragma: no cover - compiled
    """(3, 3) ``pin.exp3(v)`` of a rotation vector v (3,): Pinocchio's operations in its order
    (t² = |v|² + ε², the Taylor forms below :data:`_TAYLOR_3`; tested bit for bit)."""
    eps = 2.220446049250313e-16
    t2 = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + eps * eps
    t = math.sqrt(t2)
    st, ct = math.sin(t), math.cos(t)
    if t > _TAYLOR_3:
        a_vxvx, a_vx = (1.0 - ct) / t2, st / t
    else:
        a_vxvx, a_vx = 0.5 - t2 / 24.0, 1.0 - t2 / 6.0
        ct = 1.0 - t2 / 2.0
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = (a_vxvx * v[i]) * v[j]
    R[0, 1] -= a_vx * v[2]
    R[1, 0] += a_vx * v[2]
    R[0, 2] += a_vx * v[1]
    R[2, 0] -= a_vx * v[1]
    R[1, 2] -= a_vx * v[0]
    R[2, 1] += a_vx * v[0]
    for i in range(3):
        R[i, i] += ct
    return R


@kernel
def _quat_rot(quat):  # pragma: no cover - compiled
    """(3, 3) rotation of a quaternion (x, y, z, w): :func:`_quat_matrix` (Eigen's
    ``toRotationMatrix``, its operations in its order; tested bit for bit)."""
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - (tyy + tzz), txy - twz, txz + twy
    R[1, 0], R[1, 1], R[1, 2] = txy + twz, 1.0 - (txx + tzz), tyz - twx
    R[2, 0], R[2, 1], R[2, 2] = txz - twy, tyz + twx, 1.0 - (txx + tyy)
    return R


@kernel
def _plan_loads_foot(k, i, F0_sum, swing_nom, swung, load):  # pragma: no cover - compiled
    """:meth:`FootholdStabilizer._plan_loads` of foot i, with ``load`` > 0 (0 = the rule is
    off: False)."""
    return (load > 0.0 and swing_nom[k] == -1 and F0_sum[k, i] > load
            and F0_sum[k, i] >= F0_sum[max(k - 1, 0), i] and not swung[i])


@kernel
def _contacts_kernel(k, foot_pos, foot_rot, F, swing_nom, F0_sum, contact, count, sole_f,
                     hold_p, hold_R, hold_delta, late_on, swung, st):  # pragma: no cover
    """The sensing of :meth:`FootholdStabilizer.reference` before its step, in place: the
    measured soles (:meth:`~FootholdStabilizer.soles`) and their low-passed ``sole_f``, the
    debounced contacts (``contact``, ``count``: the detector's arrays) with the latch of a
    foot that touched down (:meth:`~FootholdStabilizer._contacts`), ``reland_load``
    (:meth:`~FootholdStabilizer._reland`). ``st``: the settings of :func:`_footholds_kernel`.
    Each operation is the numpy form's, in its order (a sole's force sum left to right, as
    numpy sums four numbers)."""
    ankle_h, b_sole, on, off, debounce, lo, reland = st[6], st[17], st[18], st[19], st[20], \
        st[21], st[22]
    p = np.empty((2, 3))
    for i in range(2):
        for r in range(3):
            p[i, r] = foot_pos[i, r] - ankle_h * foot_rot[i, r, 2]
            sole_f[i, r] += b_sole * (p[i, r] - sole_f[i, r])
    for i in range(2):  # foot by foot: a latch reads the other foot's contact as it is then
        f = F[i, 0] + F[i, 1] + F[i, 2] + F[i, 3]
        if lo > 0.0 and contact[i] and swing_nom[k] == i and f < lo:
            f = 0.0  # in its nominal swing: it lifts off below liftoff_swing
        change = (f < off) if contact[i] else (f > on)
        count[i] = count[i] + 1 if change else 0
        if count[i] < debounce:
            continue
        contact[i] = not contact[i]
        count[i] = 0
        if contact[i]:  # touched down: latched where it is (_latch)
            o = 1 - i
            for r in range(3):
                hold_p[i, r] = p[i, r]
                for c in range(3):
                    hold_R[i, r, c] = hold_R[o, r, c] if contact[o] else foot_rot[i, r, c]
            hold_delta[i] = _defl(F[i], st[4], st[5])
            late_on[i] = False
            swung[i] = False
    for i in range(2):  # reland_load: sent back down
        if not contact[i] and _plan_loads_foot(k, i, F0_sum, swing_nom, swung, reland):
            swung[i] = True


@kernel
def _footholds_kernel(sense, foot_pos_m, foot_rot_m, count, k, kk, foot_pos, left_weight,
                      base_plan, com_plan, zmp_plan, R_feet, swing_nom, F0, F0_sum, base_pos,
                      base_quat, R_base_plan, a, start_p, start_R, com, vcom, F, P, contact,
                      hold_p, hold_R, hold_delta, sole_f, offset, pelvis_err, late_on, late_p,
                      descent, swung, ankle, p3_dz, fdc, mod_prev, qd_mod, qd_mod_prev, qdd_mod,
                      swing_age, hips, st, flags, own_off, k_cop, no_gains, q0, dq0, ddq0, q, qd,
                      qdd, xi_err, zmp0, p_d):  # pragma: no cover
    """:meth:`FootholdStabilizer._step_numpy` (not the first step) and
    :meth:`FootholdStabilizer._swing_feedforward` in one pass, with ``sense`` the soles and
    contacts before them (:func:`_contacts_kernel` of the model's feet ``foot_pos_m``,
    ``foot_rot_m`` and the detector's ``count``): the state arrays in place; the CoP gains
    ``k_cop`` (2,), or ``no_gains`` in single support with ``own_off``
    (:meth:`FootholdStabilizer._cop_gains`);
    ``R_base_plan`` (N, 3, 3) the plan's pelvis rotations, ``a`` the weight of the start pose
    (``start_p`` (3,), ``start_R`` (3,) its rotation's log) blended into the pelvis target;
    ``com``, ``vcom`` (3,) the measured COM and its velocity; q (18,) enters as a copy of q0
    and leaves as q_ref; qd (18,), xi_err, zmp0, p_d (2,) are written, qdd (18,) too when the
    swing feed-forward acts (returns whether it did: else q̈_ref = ddq0).
    ``st``: the settings (dt, ω, tau_foothold, swing_pelvis_tau, pad k, pad thickness, ankle
    height, descent speed, qd_filter, L1, L2, L3, cop_margin, touch-down force, tau_ankle,
    tau_ankle_swing, ankle_max, then those of :func:`_contacts_kernel`, hold_load, the
    swing_qdd filter's β and settle steps, k_dcm_single, k_dcm_double); ``flags``:
    pad_feedforward, swing_from_measured, swing_position_measured, swing_pelvis_tau > 0,
    swing_qdd. Each operation is
    the numpy step's, in its order; the matrix products are ``np.dot`` (the BLAS numpy uses)."""
    dt, omega, tau_fh, tau_pe, pk, pt = st[0], st[1], st[2], st[3], st[4], st[5]
    ankle_h, v_desc, qd_filter, L1, L2, L3 = st[6], st[7], st[8], st[9], st[10], st[11]
    if sense:
        _contacts_kernel(k, foot_pos_m, foot_rot_m, F, swing_nom, F0_sum, contact, count, sole_f,
                         hold_p, hold_R, hold_delta, late_on, swung, st)
    single = contact[0] != contact[1]
    gains = no_gains if (own_off and single) else k_cop
    k_dcm = st[26] if single else st[27]
    R_base = _quat_rot(base_quat)
    w_start = np.empty(3)
    for r in range(3):
        w_start[r] = a * start_R[r]
    R_pel = np.dot(R_base_plan[k], _exp3(w_start))
    # the feet that take the held target (FootholdStabilizer._held)
    held = np.empty(2, np.bool_)
    for i in range(2):
        held[i] = contact[i] or _plan_loads_foot(k, i, F0_sum, swing_nom, swung, st[23])
    fp = foot_pos[k]
    w = np.empty(2)
    if contact[0] and contact[1]:
        w[0] = left_weight[k]
        w[1] = 1.0 - left_weight[k]
    elif contact[0]:
        w[0], w[1] = 1.0, 0.0
    else:
        w[0], w[1] = 0.0, 1.0
    target = np.dot(w, hold_p - fp)
    x0 = base_plan[k, 0] + target[0]
    x1 = base_plan[k, 1] + target[1]
    z = 0.0
    for i in range(2):
        if w[i] > 0.0:
            n = hold_R[i, :, 2]
            p = hold_p[i]
            z += w[i] * (p[2] - (n[0] * (x0 - p[0]) + n[1] * (x1 - p[1])) / n[2])
    target[2] = z
    b = dt / tau_fh
    for r in range(3):
        offset[r] += b * (target[r] - offset[r])
    dto = dt * omega
    for r in range(2):
        xi0 = com_plan[kk, r] + offset[r] + (com_plan[kk + 1, r] - com_plan[kk, r]) / dto
        xi_err[r] = (com[r] + vcom[r] / omega) - xi0  # the measured DCM − ξ_0
        zmp0[r] = zmp_plan[k, r] + offset[r]
        p_d[r] = zmp0[r] + k_dcm * xi_err[r]
    p_pel = np.empty(3)
    for r in range(3):
        p_pel[r] = (base_plan[k, r] + offset[r]) + a * start_p[r]
    p_swing = p_pel
    if flags[3]:
        if not (late_on[0] or late_on[1]):
            b = dt / tau_pe
            for r in range(3):
                pelvis_err[r] += b * ((base_pos[r] - p_pel[r]) - pelvis_err[r])
        p_swing = p_pel + pelvis_err
    leg = np.empty(6)
    for i in range(2):
        if held[i]:
            R_t = hold_R[i]
            n_i = R_t[:, 2]
            p_t = hold_p[i].copy()
            if flags[0]:
                s = _defl(F0[k, i], pk, pt) - hold_delta[i]
                for r in range(3):
                    p_t[r] -= s * n_i[r]
            s3 = (0.5 - i) * fdc
            for r in range(3):
                p_t[r] += p3_dz[i] * n_i[r]
            for r in range(3):
                p_t[r] -= s3 * n_i[r]
            pp, Rp = p_pel, R_pel
        else:  # FootholdStabilizer._swing_target
            j = 1 - i
            Rg = hold_R[j]
            Rj = R_feet[k, j]
            rel = np.dot(Rj.T, fp[i] - fp[j])
            R_rel = np.dot(Rj.T, R_feet[k, i])
            dj = _defl(F[j], pk, pt)
            p_t = (sole_f[j] + dj * Rg[:, 2]) + np.dot(Rg, rel)
            R_t = np.dot(Rg, R_rel)
            if swing_nom[k] == i:
                swung[i] = True
            elif swung[i]:
                if not late_on[i]:
                    late_on[i] = True
                    late_p[i] = p_t
                    descent[i] = 0.0
                descent[i] += v_desc * dt
                p_t = late_p[i] - descent[i] * Rg[:, 2]
            if flags[1]:
                pp = base_pos if flags[2] else p_swing
                Rp = R_base
            else:
                pp, Rp = p_swing, R_pel
        ank = p_t + ankle_h * R_t[:, 2]
        if _leg_kernel(hips[i], Rp, pp, ank, R_t, L1, L2, L3, leg):
            for r in range(6):
                q[6 * i + r] = leg[r]
    _cop_kernel(F, P, F0[k], contact, xi_err, gains, k_dcm, st[12], st[13], dt, st[14],
                st[15], st[16], ankle)
    q[4] += ankle[0, 0]
    q[10] += ankle[1, 0]
    q[5] += ankle[0, 1]
    q[11] += ankle[1, 1]
    beta = dt / (qd_filter + dt)
    for r in range(18):
        mod = q[r] - q0[r]
        qd_mod[r] += beta * ((mod - mod_prev[r]) / dt - qd_mod[r])
        mod_prev[r] = mod
        qd[r] = dq0[r] + qd_mod[r]
    if not flags[4]:
        return False
    # FootholdStabilizer._swing_feedforward: the swing leg's q̈ of its modification
    _qdd_kernel(qd_mod, qd_mod_prev, qdd_mod, st[24], dt, False)
    acted = False
    for i in range(2):
        swing_age[i] = 0 if contact[i] else swing_age[i] + 1
        if swing_age[i] > st[25] and not late_on[i] and swing_nom[k] == i:
            if not acted:
                acted = True
                for r in range(18):
                    qdd[r] = ddq0[r]
            for r in range(6 * i, 6 * i + 6):
                qdd[r] += qdd_mod[r]
    return acted


__all__ = ["FootholdStabilizer", "StabilizerConfig", "centre_of_pressure", "leg_angles", "tilt"]
