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
* **the ankle CoP loop with DCM feedback** (:mod:`.cop`): p_d = 0_zmp + k_dcm (ξ − ξ_0) is
  the desired ZMP q_ref asks of the ground (:attr:`FootholdQRef.p_d`);
* the pelvis upright in the world with its planned yaw; a start pose other than the nominal
  one (the robot standing perpendicular to a slope) is blended into it with ``tau_start``.

P1 tracks q_ref (eq. 3 with q_ref in place of q0); q̇_ref = q̇0 + d/dt (q_ref − q0)
low-passed with ``qd_filter``, q̈_ref = q̈0 plus, on the swing leg from shortly after its
lift-off (``swing_qdd``), d/dt of that low-passed rate (the derivatives of q_ref itself, once
and twice, were measured worse: the flat walk fell at 5.4 s; the second derivative on every
leg jumps where a foot is latched).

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
from bipedrl.control.qref.cop import ankle_cop_loop
from bipedrl.control.qref.kernel import (
    Memory,
    Nominal,
    Out,
    Plan,
    Sensed,
    Start,
    footholds_step,
    qdd_filter,
)
from bipedrl.control.qref.settings import QRefConfig, kernel_settings
from bipedrl.control.qref.targets import ANKLE_PITCH, ANKLE_ROLL, leg_kernel, quat_matrix
from bipedrl.gait.ik import hip_offsets
from bipedrl.model.dynamics import RobotModel
from bipedrl.robot.frames import quat_to_matrix
from bipedrl.robot.joints import LEG_SLICES
from bipedrl.state import Reference, State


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
        self._plan = Plan(gait.foot_pos, gait.left_weight, gait.base_pos, gait.com,
                          gait.zmp_model, self._R_feet, self._R_base, self._swing_nom,
                          gait.sole_forces0, self._F0_sum, self.hips)
        self.p2_in_mix = False
        """A P2 is in the mix (set by :class:`~bipedrl.control.hybrid.HybridController`): it
        takes the ankle loop in single support (:meth:`absorb_p2`)."""
        self._phase = DebouncedContact(cfg.touchdown_force, cfg.liftoff_force, cfg.debounce)
        self.compiled = True
        """Every step after the first in one compiled pass (False: the numpy step)."""
        self._settings_of: QRefConfig | None = None  # the config the record below is of
        self._settings = kernel_settings(cfg, dt, self.omega, self.ankle_h, self._L,
                                         (self._phase.on, self._phase.off, self._phase.debounce))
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
        self.xi_err = np.zeros(2)  # the measured DCM − ξ_0, m
        self.p3_dz = np.zeros(2)  # P3's displacement of each held foot along the normal, m
        self.pelvis_err: np.ndarray | None = None  # low-passed pelvis position error, m
        self.p_d = np.zeros(2)
        """(2,) the desired ZMP q_ref asks of the ground, p_d = 0_zmp + k_dcm (ξ − ξ_0), m
        (P2 regulates the ZMP to it)."""
        self.zmp0 = np.zeros(2)  # nominal ZMP at the footholds, m
        self._start: tuple[np.ndarray, np.ndarray] | None = None  # start pose − nominal
        self._mod_prev: np.ndarray | None = None
        self._qd_mod = np.zeros(18)
        self._qd_mod_prev = np.zeros(18)
        self._qdd_mod = np.zeros(18)
        self._swing_age = np.zeros(2, dtype=np.int64)  # control steps each foot is in the air

    # --- P2 and P3 through q_ref (Sect. 4.4) ---------------------------------------------
    def absorb_p2(self, tau_p2: np.ndarray) -> None:
        """Take P2's torques (18,) N·m as rates of the ankle references (next step's q_ref),
        Δθ̇ = P̂2 / ``p2_damping``, in single support only (double support is the own loop's:
        the gate holds P2's torque there, it would drift)."""
        if bool(self.contact[0]) == bool(self.contact[1]):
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
        self.p3_dz[:] = 0.0
        if foot >= 0:
            n = self.hold_R[foot][:, 2]
            self.p3_dz[foot] = -float(n @ F_c[:3]) / self.cfg.p3_stiffness

    # --- sensing (the numpy form; compiled: :mod:`.contacts`) ----------------------------
    def soles(self) -> tuple[np.ndarray, np.ndarray]:
        """((2, 3) sole origins, (2, 3, 3) orientations) of the measured feet, world."""
        R = self.model.foot_rot
        return self.model.foot_pos - self.ankle_h * R[:, :, 2], R

    def _deflection(self, forces: np.ndarray) -> float:
        """Mean static deflection of a sole's four pads, m (:func:`.contacts.pad_sink` in
        Python floats)."""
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

    def _reland(self, k: int) -> None:
        """``reland_load``: a foot the plan loads in double support (nominal load above it, not
        falling) that has lost its contact since it landed is sent back down: marked as past
        its swing, so this step's target is a descent along the ground normal until it lands
        (and is latched there)."""
        if self._swing_nom[k] != -1:
            return
        F0, F0_prev = self._F0_sum[k], self._F0_sum[max(k - 1, 0)]
        loads = (F0 > self.cfg.reland_load) & (F0 >= F0_prev) & ~self._swung
        self._swung |= loads & ~self.contact

    def _ground_z(self, i: int, xy: np.ndarray) -> float:
        """Height at ``xy`` of the plane of held foot i (through its held sole, normal the held
        sole's z), m (the plan's ground is z = 0)."""
        assert self.hold_p is not None
        p, n = self.hold_p[i], self.hold_R[i][:, 2]
        return float(p[2] - (n[0] * (xy[0] - p[0]) + n[1] * (xy[1] - p[1])) / n[2])

    def _measured_dcm(self) -> np.ndarray:
        m = self.model
        pin.centerOfMass(m.model, self._data, m.q_pin, m.v_pin, False)
        return self._data.com[0][:2] + self._data.vcom[0][:2] / self.omega

    # --- the step -----------------------------------------------------------------------
    def reference(self, state: State, ref: Reference) -> Reference:
        """q_ref, q̇_ref, q̈_ref (a :class:`~bipedrl.state.Reference` with 0_zmp at the
        footholds) in place of q0, q̇0, q̈0 of ``ref`` at this step."""
        c, g, dt = self.cfg, self.gait, self.dt
        n = len(g.t)
        k = min(int(round(state.t / dt)), n - 1)
        kk = min(k, n - 2)
        first = self.hold_p is None
        if not (first or not self.compiled or self._mod_prev is None
                or (self.pelvis_err is None and c.swing_pelvis_tau > 0.0)):
            return self._step_compiled(state, ref, k, kk)  # every step after a (re)start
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
            qdd_filter(self._qd_mod, self._qd_mod_prev, self._qdd_mod, beta, dt, first)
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

    def _kernel_record(self):
        """The settings record of the current ``cfg`` (rebuilt when the config is replaced
        between steps; the contact thresholds are the detector's, set at construction)."""
        c = self.cfg
        if self._settings_of is not c:
            ph = self._phase
            self._settings = kernel_settings(c, self.dt, self.omega, self.ankle_h, self._L,
                                             (ph.on, ph.off, ph.debounce))
            self._settings_of = c
        return self._settings

    def _own_off(self) -> bool:
        """The own CoP loop is off in single support: P2 takes it (unless ``cop_with_p2``)."""
        return self.p2_in_mix and not self.cfg.cop_with_p2

    def _step_compiled(self, state: State, ref: Reference, k: int, kk: int) -> Reference:
        """:meth:`_step_numpy` after the first step, with the contacts before it and the swing
        feed-forward (:meth:`_swing_feedforward`) after, in one compiled pass
        (:func:`~.kernel.footholds_step`: the same arithmetic in the same order, the small
        matrix products by the same BLAS as numpy's — bit for bit the numpy step, tested)."""
        c = self.cfg
        assert self._start is not None and self.hold_p is not None
        assert self._mod_prev is not None
        st = self._kernel_record()
        # the measured COM from the forward kinematics of (q, v) that this step's model update
        # left in its data (the same numbers as centerOfMass(q, v) on our own data, without
        # a second forward pass)
        m = self.model
        com = pin.centerOfMass(m.model, m.data, pin.KinematicLevel.VELOCITY, False)
        q0 = np.asarray(ref.q0, float)
        out = Out(q=q0.copy(), qd=np.empty(18), qdd=np.empty(18), xi_err=np.empty(2),
                  zmp0=np.empty(2), p_d=np.empty(2))
        self.xi_err, self.zmp0, self.p_d = out.xi_err, out.zmp0, out.p_d
        pe = self.pelvis_err if self.pelvis_err is not None else np.zeros(3)
        sensed = Sensed(m.foot_pos, m.foot_rot, state.sole_forces, state.corner_points,
                        state.base_pos, state.base_quat, com, m.vcom)
        mem = Memory(self._phase.contact, self._phase._count, self.hold_p, self.hold_R,
                     self.hold_delta, self.sole_f, self.offset, pe, self._late_on, self._late_p,
                     self.descent, self._swung, self.ankle, self.p3_dz, self._mod_prev,
                     self._qd_mod, self._qd_mod_prev, self._qdd_mod, self._swing_age)
        start = Start(math.exp(-state.t / c.tau_start), self._start[0], self._start[1])
        nominal = Nominal(q0, np.asarray(ref.dq0, float), np.asarray(ref.ddq0, float))
        swing_ff = footholds_step(k, kk, st, self._plan, sensed, mem, start, nominal, out,
                                  self._own_off())
        return Reference(q0=out.q, dq0=out.qd, ddq0=out.qdd if swing_ff else ref.ddq0,
                         zmp0=self.zmp0, sole_forces0=ref.sole_forces0, support=ref.support,
                         F0_landing=ref.F0_landing)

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
            R0 = quat_matrix(state.base_quat)
            self._start = (state.base_pos - p_pel, pin.log3(R_pel.T @ R0))
        if self._start is not None:
            a = math.exp(-state.t / c.tau_start)
            p_pel = p_pel + a * self._start[0]
            R_pel = R_pel @ pin.exp3(a * self._start[1])
        R_base = quat_matrix(state.base_quat)
        q = np.array(ref.q0, float)
        p_swing = p_pel
        if c.swing_pelvis_tau > 0.0:
            e = state.base_pos - p_pel
            if self.pelvis_err is None:
                self.pelvis_err = e.copy()
            if not (self._late_on[0] or self._late_on[1]):  # frozen in a late descent
                self.pelvis_err += (dt / c.swing_pelvis_tau) * (e - self.pelvis_err)
            p_swing = p_pel + self.pelvis_err
        for i in (0, 1):
            if self.contact[i]:
                p_t, R_t = self.hold_p[i].copy(), self.hold_R[i]
                n_i = R_t[:, 2]
                # lowered by the pad's sink under the nominal load
                p_t -= (self._deflection(g.sole_forces0[k, i]) - self.hold_delta[i]) * n_i
                p_t += self.p3_dz[i] * n_i  # P3 (eq. 11–14) as a displacement
                p_pelvis, R_pelvis = p_pel, R_pel
            else:  # hung from the measured pelvis orientation
                p_t, R_t = self._swing_target(i, k, state)
                p_pelvis, R_pelvis = p_swing, R_base
            ankle = p_t + self.ankle_h * R_t[:, 2]
            if leg_kernel(self.hips[i], R_pelvis, np.asarray(p_pelvis, float), ankle, R_t,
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

    def _swing_target(self, i: int, k: int, state: State) -> tuple[np.ndarray, np.ndarray]:
        """The swing sole's pose (:func:`.targets.swing_target` in numpy)."""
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

    def cop_gains(self, single: bool) -> tuple[np.ndarray, float]:
        """(k_cop (2,), k_dcm) of this step: the own loop is off in single support while P2
        takes it (:meth:`_own_off`)."""
        c = self.cfg
        off = self._own_off() and single
        return (np.zeros(2) if off else np.asarray(c.k_cop, float),
                c.k_dcm_single if single else c.k_dcm_double)

    def _cop_control(self, state: State, k: int, single: bool) -> None:
        """Integrate the ankle corrections toward the desired CoP of each loaded foot, with
        their leaks and bounds (:func:`.cop.ankle_cop_loop`)."""
        gains, k_dcm = self.cop_gains(single)
        ankle_cop_loop(state.sole_forces, state.corner_points, self.gait.sole_forces0[k],
                       self.contact, self.xi_err, gains, k_dcm, self._kernel_record(),
                       self.ankle)


__all__ = ["FootholdQRef"]
