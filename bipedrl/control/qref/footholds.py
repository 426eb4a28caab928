"""Sect. 4.4: q_ref by COG balancing on the footholds, each control step.

q_ref, q̇_ref, q̈_ref from the nominal gait, the sole sensors and the measured base, by the
analytic leg inverse kinematics of a pelvis pose and two foot poses. What each part is for was
measured on the flat 10-step walk (without it P1 alone falls at 6.66 s):

* **contacts** (:mod:`.contacts`): a foot in contact is held where it touched down (latched
  at the measured, debounced touch-down); one that loses its contact after it landed, while
  the plan loads it, descends until it lands again (``reland_load``);
* **footholds**: the nominal motion follows the feet where they are: the pelvis, the COM and
  the nominal ZMP 0_zmp are shifted by the offset of the held feet from their planned places
  (by the nominal share of the load in double support, low-passed with ``tau_foothold``);
* **targets** (:mod:`.targets`): a held foot lowered by its pad's sink under the nominal load;
  the swing foot aimed at the ground under the support foot, solved from the *measured* pelvis
  orientation and the pelvis target moved by its low-passed position error
  (``swing_pelvis_tau``);
* **the capture step** (``capture.*``, on in ``hybrid``; :func:`.targets.capture_shift`): in single
  support the swing foot's landing moves by the DCM error the support ankle cannot hold,
  grown to the nominal touch-down (ξ_td ≈ p + (ξ − p) e^{ω T}), bounded, no leg crossing; the
  footholds then carry the plan (pelvis, COM, ξ_0, 0_zmp) to where the foot landed;
* **the ankle CoP loop with DCM feedback** (:mod:`.cop`): p_d = 0_zmp + k_dcm (ξ − ξ_0) is
  the desired ZMP q_ref asks of the ground (:attr:`FootholdQRef.p_d`);
* **each leg's yield** (:mod:`.compliance`, ``leg_damper``): a leg lengthens at
  −(F_i − w_i F̄) / c, its sole's force beyond the plan's share of the summed force, put on
  q_ref, q̇_ref and q̈_ref through ∂q_leg/∂z of its pelvis target — the landing softened, the
  double support's weight transfer followed at the force level, the pads' vertical mode damped;
* the pelvis upright in the world with its planned yaw; a start pose other than the nominal
  one (the robot standing perpendicular to a slope) is blended into it with ``tau_start``;
  with ``reach_ratio`` it is lowered by the constant δ that keeps the plan's legs within
  reach on the ground plane the latched feet measure (:mod:`.reach`).

P1 tracks q_ref (eq. 3 with q_ref in place of q0); q̇_ref = q̇0 + d/dt (q_ref − q0)
low-passed with ``qd_filter``, q̈_ref = q̈0 plus, on the swing leg from shortly after its
lift-off (``swing_qdd``), d/dt of that low-passed rate (the derivatives of q_ref itself, once
and twice, were measured worse: the flat walk fell at 5.4 s; the second derivative on every
leg jumps where a foot is latched); the legs' yield adds its own rate and acceleration to
both legs (:mod:`.compliance`).

**P2 and P3 act through q_ref** (in the ``hybrid`` mix): P2's ankle torques become rates of the
ankle references in single support (:meth:`FootholdQRef.absorb_p2`, where they replace the own
CoP loop unless ``cop_with_p2``), P3's corrective force a displacement of the landing foot's
held target (:meth:`FootholdQRef.absorb_p3`). Added as torques, both threw the walk at the
first landing (P2 alone fell at 4.7–4.9 s, P3 alone at 6.3 s).

**What a residual would offset** (the inputs that shape q_ref): the desired ZMP
:attr:`FootholdQRef.p_d` (and the DCM error ``xi_err`` it is made of), the footholds
``hold_p`` (held soles) and their ``offset`` of the nominal motion, and the ankle references'
corrections ``ankle`` (2, 2).

The controller sees only :class:`~bipedrl.state.State` (the sole sensors, the joints, the
base) and its own model; the ground is unknown to it.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bipedrl.balance.support import DebouncedContact
from bipedrl.control.qref.contacts import pad_sink, sense_contacts
from bipedrl.control.qref.kernel import (
    MEMORY_FLOATS,
    OUT_SIZE,
    Memory,
    Plan,
    Sensed,
    foothold_target,
    footholds_step,
    memory_views,
    out_views,
    pack_plan,
)
from bipedrl.control.qref.reach import leg_geometry, pelvis_drop, smoothstep
from bipedrl.control.qref.settings import QRefConfig, kernel_settings
from bipedrl.control.qref.targets import ANKLE_PITCH, ANKLE_ROLL, quat_matrix
from bipedrl.gait.clock import PhaseClock, plan_events
from bipedrl.gait.ik import hip_offsets
from bipedrl.model.dynamics import RobotModel
from bipedrl.robot.frames import quat_to_matrix
from bipedrl.state import Reference, State


def swing_bounds(swing_nom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """((N,), (N,)) int64: for each sample of a nominal swing, its first sample and the sample
    after its last (the nominal touch-down); -1 outside the swings."""
    n = len(swing_nom)
    lo, td = np.full(n, -1, np.int64), np.full(n, -1, np.int64)
    k = 0
    while k < n:
        if swing_nom[k] < 0:
            k += 1
            continue
        e = k
        while e < n and swing_nom[e] == swing_nom[k]:
            e += 1
        lo[k:e], td[k:e] = k, e
        k = e
    return lo, td


class FootholdQRef:
    """q_ref each control step (module docstring). Call :meth:`reference` after
    ``model.update(state)`` of this step."""

    def __init__(self, model: RobotModel, gait, cfg: QRefConfig, dt: float):
        self.model = model
        self.gait = gait
        self.cfg = cfg
        self.dt = dt
        self.params = model.params
        self.hips = hip_offsets(model.params)  # (2, 3) in the pelvis frame
        self.ankle_h = model.params.geometry.ankle_height
        self.omega = math.sqrt(9.81 / cfg.com_height)
        self._data = model.model.createData()  # the measured COM
        self._com = model.data.com[0]  # (3,) the COM of the model's data (a view into it)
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
        self._swing_lo, self._swing_td = swing_bounds(self._swing_nom)
        self._plan = Plan(gait.foot_pos, gait.left_weight, gait.base_pos, gait.com,
                          gait.zmp_model, self._R_feet, self._R_base, self._swing_nom,
                          gait.sole_forces0, self._F0_sum, self.hips, self._swing_lo,
                          self._swing_td)
        self._plan_fields = pack_plan(self._plan)  # as footholds_step takes it
        self._n = len(gait.t)  # plan samples
        self.p2_in_mix = False
        """A P2 is in the mix (set by :class:`~bipedrl.control.hybrid.HybridController`): it
        takes the ankle loop in single support (:meth:`absorb_p2`)."""
        self._phase = DebouncedContact(cfg.touchdown_force, cfg.liftoff_force, cfg.debounce)
        self.clock = PhaseClock(plan_events(self._swing_nom, self._F0_sum, cfg.liftoff_force,
                                            cfg.debounce), dt, cfg.clock)
        """The gait clock (phases by contact, ``cfg.clock``): the plan sample of each step."""
        self._k_plan = 0
        self._settings_of: QRefConfig | None = None  # the config the record below is of
        self._settings = kernel_settings(cfg, dt, self.omega, self.ankle_h, self._L,
                                         (self._phase.on, self._phase.off, self._phase.debounce))
        self._settings_array = np.array([self._settings])
        """(1,) the settings record in an array, as :func:`~.kernel.footholds_step` takes it."""
        self._reach_geo = leg_geometry(gait, self.hips, self._L, self.ankle_h)
        self.reset_episode()

    @property
    def contact(self) -> np.ndarray:
        """(2,) debounced contact of [left, right] (the detector's own array)."""
        return self._phase.contact

    def reset_episode(self) -> None:
        self._phase.reset()
        self.clock.reset()
        self._k_plan = 0
        self._started = False  # the first step latches the feet (:meth:`_begin`)
        # q_ref's state arrays (the kernel's Memory): views of three arrays, made once an
        # episode (:func:`~.kernel.memory_views`), written in place by the steps
        self._floats = np.zeros(MEMORY_FLOATS)
        self._flags = np.zeros(4, dtype=np.bool_)
        self._swing_age = np.zeros(2, dtype=np.int64)  # control steps each foot is in the air
        mem = memory_views(self._phase.contact, self._phase._count, self._floats, self._flags,
                           self._swing_age)
        self.hold_p = mem.hold_p  # (2, 3) held soles, world
        self.hold_R = mem.hold_R  # (2, 3, 3) their orientations
        self.hold_R[:] = np.eye(3)
        self.hold_delta = mem.hold_delta  # pad deflection at the latch, m
        self.sole_f = mem.sole_f  # (2, 3) low-passed measured soles
        self.offset = mem.offset  # foothold offset of the nominal motion, m
        self._late_on = mem.late_on  # the foot is in a late descent
        self._late_p = mem.late_p  # where its late descent started, world
        self.descent = mem.descent
        # it left the ground since it landed (its nominal swing started, or ``reland_load``):
        # past the nominal swing it descends until it lands
        self._swung = mem.swung
        self.ankle = mem.ankle  # [pitch, roll] corrections of each ankle, rad
        # the step's outputs: views of one array, written whole by each step (its Reference
        # holds them until the next step, which writes them again)
        self._out = np.zeros(OUT_SIZE)
        out = out_views(self._out)
        self._q, self._qd, self._qdd = out.q, out.qd, out.qdd  # q_ref, q̇_ref, q̈_ref
        self.xi_err = out.xi_err  # the measured DCM − ξ_0, m
        self.p3_dz = mem.p3_dz  # P3's displacement of each held foot along the normal, m
        self._p3_on = False  # p3_dz was set by the last absorb_p3 (else it is zero)
        self.pelvis_err = mem.pelvis_err  # low-passed pelvis position error, m
        self.p_d = out.p_d
        """(2,) the desired ZMP q_ref asks of the ground, p_d = 0_zmp + k_dcm (ξ − ξ_0), m
        (P2 regulates the ZMP to it)."""
        self.zmp0 = out.zmp0  # nominal ZMP at the footholds, m
        self.dq_dz = out.dq_dz
        """(2, 6) ∂q_leg/∂z of each leg's pelvis target at this step (``leg_damper``; 0 off),
        rad/m."""
        self.yield_s = mem.yield_s
        """The legs' yield (``leg_damper``, :mod:`.compliance`): F̄ N, then Δz m, Δż m/s and
        Δz̈ m/s² of [left, right]."""
        self._ref = Reference(q0=self._q, dq0=self._qd, ddq0=self._qdd, zmp0=self.zmp0)
        """What :meth:`reference` returns (q_ref's arrays; the nominal's fields set each step)."""
        self._start: np.ndarray | None = None  # start pose − nominal (6,): p, log R
        self._mod_prev = mem.mod_prev  # q_ref − q0 of the last step, rad
        self._qd_mod = mem.qd_mod
        self._qd_mod_prev = mem.qd_mod_prev
        self._qdd_mod = mem.qdd_mod
        self.step_adj = mem.step_adj
        """(2, 4) the capture step's move of each foot's landing, [x, y] in the support sole's
        ground frame low-passed, then the same rate-limited before the low-pass, m (0 while
        the foot is held)."""
        self.pelvis_drop = 0.0
        """The pelvis lowered for the measured ground at this step (``reach_ratio``), m."""
        self._drop_ramp = (0.0, 0.0, 0.0)  # (from, to, start time) of its smoothstep: m, m, s
        self._reach_n: np.ndarray | None = None  # the ground normal δ was solved for
        self._reach_contact: tuple[bool, bool] | None = None  # the contacts it was solved at

    # --- P2 and P3 through q_ref (Sect. 4.4) ---------------------------------------------
    def absorb_p2(self, tau_p2: np.ndarray) -> None:
        """Take P2's torques (18,) N·m as rates of the ankle references (next step's q_ref),
        Δθ̇ = P̂2 / ``p2_damping``, in single support only (double support is the own loop's:
        the gate holds P2's torque there, it would drift)."""
        c0, c1 = self._phase.contact.tolist()
        if c0 == c1:
            return
        d_pitch, d_roll = self.cfg.p2_damping
        dt, a = self.dt, self.ankle
        t = tau_p2.tolist()  # (python floats: the same products as numpy's, cheaper to read)
        (p0, r0), (p1, r1) = a.tolist()
        a[0, 0] = p0 + dt * t[ANKLE_PITCH[0]] / d_pitch
        a[0, 1] = r0 + dt * t[ANKLE_ROLL[0]] / d_roll
        a[1, 0] = p1 + dt * t[ANKLE_PITCH[1]] / d_pitch
        a[1, 1] = r1 + dt * t[ANKLE_ROLL[1]] / d_roll

    def absorb_p3(self, foot: int, F_c: np.ndarray) -> None:
        """P3's corrective wrench F_c (6,) on ``foot`` (−1: none) as the landing foot's target
        displacement −F_c,n / ``p3_stiffness`` along the ground normal (next step's q_ref)."""
        if foot < 0 and not self._p3_on:
            return  # no wrench now nor at the last step: p3_dz is zero
        self.p3_dz.fill(0.0)
        self._p3_on = foot >= 0
        if foot >= 0:
            n = self.hold_R[foot][:, 2]
            self.p3_dz[foot] = -float(n @ F_c[:3]) / self.cfg.p3_stiffness

    def soles(self) -> tuple[np.ndarray, np.ndarray]:
        """((2, 3) sole origins, (2, 3, 3) orientations) of the measured feet, world."""
        R = self.model.foot_rot
        return self.model.foot_pos - self.ankle_h * R[:, :, 2], R

    # --- the step -----------------------------------------------------------------------
    def plan_step(self, n: int) -> int:
        """The plan sample of control step ``n`` (call once a step, before :meth:`reference`):
        ``n`` by the clock; with ``cfg.clock.on`` the gait clock's τ, advanced from the
        debounced contacts of the step before (:mod:`bipedrl.gait.clock`)."""
        if not self.cfg.clock.on:
            return n
        self._k_plan = 0 if n == 0 else self.clock.advance(self._phase.contact)
        return self._k_plan

    def reference(self, state: State, ref: Reference) -> Reference:
        """q_ref, q̇_ref, q̈_ref (a :class:`~bipedrl.state.Reference` with 0_zmp at the
        footholds) in place of q0, q̇0, q̈0 of ``ref`` at this step, in one compiled pass
        (:func:`~.kernel.footholds_step`). The same Reference and arrays every step of an
        episode, written again by the next step (copy what must outlive it)."""
        c, dt, n = self.cfg, self.dt, self._n
        k_t = int(round(state.t / dt)) if not c.clock.on else self._k_plan  # the plan's sample
        k = min(k_t, n - 1)
        kk = min(k, n - 2)
        st = self._kernel_record()
        # the measured COM from the forward kinematics of (q, v) that this step's model update
        # left in its data (the same numbers as centerOfMass(q, v) on our own data, without
        # a second forward pass)
        m = self.model
        pin.centerOfMass(m.model, m.data, pin.KinematicLevel.VELOCITY, False)
        com = self._com  # (into data.com[0]: the array the call returns is a copy of it)
        # the fields of Sensed, Out, Start and Nominal, in order (the step takes tuples)
        sensed = (m.arrays, state.sole_forces, state.corner_points, state.base_pos,
                  state.base_quat, com, m.vcom)  # (the model's arrays for its feet)
        first = not self._started
        if first:
            self._begin(state, k, Sensed(m.foot_pos, m.foot_rot, *sensed[1:]), st)
            # the state arrays as the step takes them: the same arrays until the next episode
            # (the steps write into them; only the start of an episode replaces them)
            self._mem_fields = self._memory_fields()
        assert self._start is not None
        q0 = ref.q0
        self.pelvis_drop = self._drop_at(state.t)
        start = (math.exp(-state.t / c.tau_start), self._start, self.pelvis_drop)
        swing_ff = footholds_step(k, kk, self._settings_array, self._plan_fields, sensed,
                                  self._mem_fields, start, (q0, ref.dq0, ref.ddq0), self._out,
                                  self._own_off(), first)
        self._reach_update(state.t)
        r = self._ref  # (one an episode, its fields set each step: ≈ 0.5 µs less than a new one)
        r.ddq0 = self._qdd if swing_ff else ref.ddq0
        r.sole_forces0, r.support, r.F0_landing = ref.sole_forces0, ref.support, ref.F0_landing
        return r

    def _begin(self, state: State, k: int, sensed: Sensed, st) -> None:
        """The first step of an episode: the contacts as the sensors say (the half-step starts
        in single support), each foot latched where it is, the contacts sensed, and the start
        pose − the nominal pelvis at the footholds (blended out with ``tau_start``)."""
        c = self.cfg
        p_meas, R_meas = self.soles()
        self._phase.reset(state.foot_normal_force() > c.touchdown_force)
        self.hold_p[:] = p_meas  # (into the views of the step's state arrays)
        self.hold_R[:] = R_meas
        self.hold_delta[:] = [pad_sink(state.sole_forces[i], c.pad_k, c.pad_thickness)
                              for i in (0, 1)]
        self.sole_f[:] = p_meas
        mem = self._memory()
        sense_contacts(k, self._plan, sensed, mem, st)
        p_pel = self.gait.base_pos[k] + foothold_target(k, self._plan, mem)
        R0 = quat_matrix(state.base_quat)
        self._start = np.concatenate((state.base_pos - p_pel, pin.log3(self._R_base[k].T @ R0)))
        """(6,) the start pose − the nominal: position (3,), m, rotation (3,) (log), rad."""
        self._started = True

    # --- the pelvis height for the measured ground (``reach_ratio``, :mod:`.reach`) ---------
    def _drop_at(self, t: float) -> float:
        """The pelvis lowering δ at time ``t`` s along its smoothstep ramp, m."""
        d0, d1, t0 = self._drop_ramp
        if d0 == d1:
            return d1
        return d0 + (d1 - d0) * smoothstep((t - t0) / self.cfg.reach_ramp)

    def _reach_update(self, t: float) -> None:
        """After a step whose contacts changed (and after the first): the ground plane of the
        held feet (their mean sole normal); where it differs from the one δ was solved for
        (the start, a touch-down on another plane) δ is solved again and ramped to from its
        present value, starting at ``t``."""
        c = self.cfg
        if c.reach_ratio <= 0.0:
            return
        c0, c1 = self._phase.contact.tolist()  # (Python bools)
        contact = (c0, c1)
        if contact == self._reach_contact:
            return  # no touch-down or lift-off: the held soles are as they were
        self._reach_contact = contact
        held = [i for i in (0, 1) if contact[i]]
        if not held:
            return
        n = sum(self.hold_R[i][:, 2] for i in held)
        n = n / np.linalg.norm(n)
        if self._reach_n is not None and float(np.max(np.abs(n - self._reach_n))) < 1e-6:
            return  # the same plane (a latch copies the standing foot's ground)
        self._reach_n = n
        now = self._drop_at(t)
        self._drop_ramp = (now, pelvis_drop(self._reach_geo, n, c.reach_ratio), t)

    def _memory(self) -> Memory:
        """q_ref's state arrays as the compiled kernels read them (the same arrays)."""
        return memory_views(*self._memory_fields())

    def _memory_fields(self) -> tuple:
        """The arrays of :meth:`_memory` as :func:`~.kernel.footholds_step` takes them (the
        detector's contact and counters, the floats and flags whose views are the other
        fields, the swing ages)."""
        return (self._phase.contact, self._phase._count, self._floats, self._flags,
                self._swing_age)

    def _kernel_record(self):
        """The settings record of the current ``cfg`` (rebuilt when the config is replaced
        between steps; the contact thresholds are the detector's, set at construction)."""
        c = self.cfg
        if self._settings_of is not c:
            ph = self._phase
            self._settings = kernel_settings(c, self.dt, self.omega, self.ankle_h, self._L,
                                             (ph.on, ph.off, ph.debounce))
            self._settings_array = np.array([self._settings])  # footholds_step's argument
            self._settings_of = c
        return self._settings

    def _own_off(self) -> bool:
        """The own CoP loop is off in single support: P2 takes it (unless ``cop_with_p2``)."""
        return self.p2_in_mix and not self.cfg.cop_with_p2


__all__ = ["FootholdQRef", "swing_bounds"]
