"""q_ref's compiled step: every control step in one pass.

The arguments are grouped into named records, read by field name:

* ``st``: the settings (:data:`~bipedrl.control.qref.settings.SETTINGS`);
* ``plan`` (:class:`Plan`): the nominal gait, sampled every control step;
* ``sensed`` (:class:`Sensed`): this step's measurements and the model's feet;
* ``mem`` (:class:`Memory`): q_ref's state, updated in place;
* ``start`` (:class:`Start`): the start pose blended into the pelvis target;
* ``nominal`` (:class:`Nominal`): q0, q̇0, q̈0 of this step;
* ``out`` (:class:`Out`): q_ref, q̇_ref, q̈_ref and the DCM error, 0_zmp and p_d, written.

(:func:`footholds_step` takes them in the forms Numba's dispatcher types and unboxes fastest,
see there.)

The numpy form of the same step is ``tests/reference_kernels.NumpyFootholdQRef``; each
operation here is the numpy step's, in its order, the matrix products ``np.dot`` (the BLAS
numpy uses): bit for bit the numpy step (tested).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bipedrl.control.qref.compliance import YIELD_SIZE, leg_yield
from bipedrl.control.qref.contacts import sense_contacts
from bipedrl.control.qref.cop import ankle_cop_loop
from bipedrl.control.qref.targets import exp3, held_target, leg_kernel, quat_rot, swing_target
from bipedrl.jit import kernel
from bipedrl.model.dynamics import model_feet


class Plan(NamedTuple):
    """What q_ref reads of the nominal gait (N samples, flat ground, world axes)."""

    foot_pos: np.ndarray  # (N, 2, 3) sole origins [left, right], m
    left_weight: np.ndarray  # (N,) the left foot's nominal share of the load, 1
    base_pos: np.ndarray  # (N, 3) pelvis, m
    com: np.ndarray  # (N, 3) COM, m
    zmp: np.ndarray  # (N, 2) the model's nominal ZMP 0_zmp, m
    R_feet: np.ndarray  # (N, 2, 3, 3) sole orientations
    R_base: np.ndarray  # (N, 3, 3) pelvis orientations
    swing_nom: np.ndarray  # (N,) the nominal swing foot: 0 left, 1 right, -1 none
    F0: np.ndarray  # (N, 2, 4) nominal sole sensor forces, N
    F0_sum: np.ndarray  # (N, 2) nominal load of each foot, N
    hips: np.ndarray  # (2, 3) hip offsets in the pelvis frame, m
    swing_lo: np.ndarray  # (N,) int: the first sample of the nominal swing at k (-1: none)
    swing_td: np.ndarray  # (N,) int: the sample after its end, the nominal touch-down


class Sensed(NamedTuple):
    """This step's measurements (world frame) and the model's feet."""

    foot_pos: np.ndarray  # (2, 3) the model's foot frames (ankle-roll axis), m
    foot_rot: np.ndarray  # (2, 3, 3) their orientations
    F: np.ndarray  # (2, 4) sole sensor forces, N
    P: np.ndarray  # (2, 4, 3) sole sensor points, m
    base_pos: np.ndarray  # (3,) pelvis, m
    base_quat: np.ndarray  # (4,) pelvis orientation (x, y, z, w)
    com: np.ndarray  # (3,) COM, m
    vcom: np.ndarray  # (3,) COM velocity, m/s


class Memory(NamedTuple):
    """q_ref's state between steps (the arrays of
    :class:`~bipedrl.control.qref.footholds.FootholdQRef`, updated in place)."""

    contact: np.ndarray  # (2,) debounced contact
    counts: np.ndarray  # (2,) the debounce counters
    hold_p: np.ndarray  # (2, 3) held soles, m
    hold_R: np.ndarray  # (2, 3, 3) held sole orientations (the ground under each foot)
    hold_delta: np.ndarray  # (2,) pad deflection at the latch, m
    sole_f: np.ndarray  # (2, 3) low-passed measured soles, m
    offset: np.ndarray  # (3,) foothold offset of the nominal motion, m
    pelvis_err: np.ndarray  # (3,) low-passed pelvis position error, m
    late_on: np.ndarray  # (2,) the foot is in a late descent
    late_p: np.ndarray  # (2, 3) where its late descent started, m
    descent: np.ndarray  # (2,) how far it descended, m
    swung: np.ndarray  # (2,) it left the ground since it landed
    ankle: np.ndarray  # (2, 2) [pitch, roll] corrections of each ankle, rad
    p3_dz: np.ndarray  # (2,) P3's displacement of each held foot along its normal, m
    mod_prev: np.ndarray  # (18,) q_ref − q0 of the previous step, rad
    qd_mod: np.ndarray  # (18,) its low-passed rate, rad/s
    qd_mod_prev: np.ndarray  # (18,) that of the previous step
    qdd_mod: np.ndarray  # (18,) the low-passed second derivative, rad/s²
    swing_age: np.ndarray  # (2,) control steps each foot is in the air
    yield_s: np.ndarray  # (7,) the legs' yield: F̄, Δz, Δż, Δz̈ of each leg (:mod:`.compliance`)
    step_adj: np.ndarray  # (2, 4) the capture step's move of each landing [x, y] low-passed,
    # [x, y] rate-limited (before the low-pass), m


class Start(NamedTuple):
    """The start pose − the nominal, blended into the pelvis target with weight ``a``."""

    a: float  # exp(−t / tau_start), 1
    p: np.ndarray  # (3,) position offset, m
    R: np.ndarray  # (3,) rotation offset (log), rad
    dz: float  # the pelvis lowered for the measured ground (``reach_ratio``), m


class Nominal(NamedTuple):
    """The nominal reference of this step, URDF order."""

    q0: np.ndarray  # (18,) rad
    dq0: np.ndarray  # (18,) rad/s
    ddq0: np.ndarray  # (18,) rad/s²


class Out(NamedTuple):
    """What the step writes (views of one (60,) array, :data:`OUT_SIZE`, in this order)."""

    q: np.ndarray  # (18,) q_ref, rad
    qd: np.ndarray  # (18,) q̇_ref, rad/s
    qdd: np.ndarray  # (18,) q̈_ref when the swing feed-forward acts, rad/s²
    xi_err: np.ndarray  # (2,) the measured DCM − ξ_0, m
    zmp0: np.ndarray  # (2,) 0_zmp at the footholds, m
    p_d: np.ndarray  # (2,) the desired ZMP, m
    dq_dz: np.ndarray  # (2, 6) ∂q_leg/∂z of each leg's pelvis target (with ``leg_damper``), rad/m


OUT_SIZE = 72
"""Floats of :class:`Out`'s fields together (18 + 18 + 18 + 2 + 2 + 2 + 12)."""


@kernel
def out_views(buf):  # pragma: no cover - compiled
    """:class:`Out` as views of ``buf`` (:data:`OUT_SIZE`,): q, q̇, q̈, ξ error, 0_zmp, p_d."""
    return Out(buf[0:18], buf[18:36], buf[36:54], buf[54:56], buf[56:58], buf[58:60],
               buf[60:72].reshape((2, 6)))


def pack_plan(plan: Plan) -> tuple[np.ndarray, np.ndarray]:
    """(floats, ints) of ``plan`` as :func:`footholds_step` takes it: the N samples of each
    float field, in the order of :class:`Plan`, then ``hips``, end to end in one C-ordered
    float64 array, and the int fields (``swing_nom``, ``swing_lo``, ``swing_td``) as the rows
    of one (3, N) int64 array (read back by :func:`plan_views`; two arrays to unbox a step
    instead of thirteen, ≈ 0.1 µs each)."""
    fields = (plan.foot_pos, plan.left_weight, plan.base_pos, plan.com, plan.zmp, plan.R_feet,
              plan.R_base, plan.F0, plan.F0_sum, plan.hips)
    parts = [np.ascontiguousarray(f, np.float64).reshape(-1) for f in fields]
    ints = np.ascontiguousarray(np.stack([plan.swing_nom, plan.swing_lo, plan.swing_td]),
                                np.int64)
    return np.concatenate(parts), ints


@kernel
def plan_views(buf, ints):  # pragma: no cover - compiled
    """:class:`Plan` of :func:`pack_plan`'s arrays (views of ``buf`` and of the rows of
    ``ints``)."""
    n = ints.shape[1]
    o1 = 6 * n
    o2 = o1 + n
    o3 = o2 + 3 * n
    o4 = o3 + 3 * n
    o5 = o4 + 2 * n
    o6 = o5 + 18 * n
    o7 = o6 + 9 * n
    o8 = o7 + 8 * n
    o9 = o8 + 2 * n
    return Plan(buf[0:o1].reshape((n, 2, 3)), buf[o1:o2], buf[o2:o3].reshape((n, 3)),
                buf[o3:o4].reshape((n, 3)), buf[o4:o5].reshape((n, 2)),
                buf[o5:o6].reshape((n, 2, 3, 3)), buf[o6:o7].reshape((n, 3, 3)), ints[0],
                buf[o7:o8].reshape((n, 2, 4)), buf[o8:o9].reshape((n, 2)),
                buf[o9:o9 + 6].reshape((2, 3)), ints[1], ints[2])


MEMORY_FLOATS = 6 + 18 + 2 + 6 + 3 + 3 + 6 + 2 + 4 + 2 + 18 + 18 + 18 + 18 + YIELD_SIZE + 8
"""Floats of :class:`Memory`'s float fields together (hold_p … qdd_mod, then yield_s and
step_adj, in its order)."""


@kernel
def memory_views(contact, counts, floats, flags, swing_age):  # pragma: no cover - compiled
    """:class:`Memory` of q_ref's state as :func:`footholds_step` takes it: the detector's
    ``contact`` and ``counts`` as they are, the float fields views of ``floats``
    (:data:`MEMORY_FLOATS`,) in the order of :class:`Memory`, ``late_on`` and ``swung`` views
    of ``flags`` (4,) (five arrays to unbox a step instead of nineteen, ≈ 0.1 µs each; the
    owner keeps these views as its attributes, the same memory)."""
    f = floats
    return Memory(contact, counts, f[0:6].reshape((2, 3)), f[6:24].reshape((2, 3, 3)),
                  f[24:26], f[26:32].reshape((2, 3)), f[32:35], f[35:38], flags[0:2],
                  f[38:44].reshape((2, 3)), f[44:46], flags[2:4], f[46:50].reshape((2, 2)),
                  f[50:52], f[52:70], f[70:88], f[88:106], f[106:124], swing_age, f[124:131],
                  f[131:139].reshape((2, 4)))


@kernel
def qdd_filter(qd_mod, qd_mod_prev, qdd_mod, beta, dt, first):  # pragma: no cover
    """The swing feed-forward's filter on the arrays of :class:`Memory`: raw = d/dt of the
    low-passed rate, the previous rate kept, the second derivative low-passed (``beta``)."""
    for j in range(qd_mod.shape[0]):
        raw = 0.0 if first else (qd_mod[j] - qd_mod_prev[j]) / dt
        qd_mod_prev[j] = qd_mod[j]
        qdd_mod[j] += beta * (raw - qdd_mod[j])


@kernel
def pelvis_target(k, st, plan, mem, start, target):  # pragma: no cover - compiled
    """The foothold offset low-passed toward ``target`` (3,) and the pelvis target (p (3,),
    R (3, 3)): the nominal at the footholds, the start pose blended in, lowered by
    ``start.dz``."""
    b = st.dt / st.tau_foothold
    offset = mem.offset
    for r in range(3):
        offset[r] += b * (target[r] - offset[r])
    w_start = np.empty(3)
    for r in range(3):
        w_start[r] = start.a * start.R[r]
    R_pel = np.dot(plan.R_base[k], exp3(w_start))
    p_pel = np.empty(3)
    for r in range(3):
        p_pel[r] = (plan.base_pos[k, r] + offset[r]) + start.a * start.p[r]
    p_pel[2] -= start.dz
    return p_pel, R_pel


@kernel
def foothold_target(k, plan, mem):  # pragma: no cover - compiled
    """(3,) the offset of the held feet from their planned places (by the nominal share of the
    load in double support), its height the ground under the pelvis (each held foot's plane,
    by the same share)."""
    contact, hold_p, hold_R = mem.contact, mem.hold_p, mem.hold_R
    w = np.empty(2)
    if contact[0] and contact[1]:
        w[0] = plan.left_weight[k]
        w[1] = 1.0 - plan.left_weight[k]
    elif contact[0]:
        w[0], w[1] = 1.0, 0.0
    else:
        w[0], w[1] = 0.0, 1.0
    target = np.dot(w, hold_p - plan.foot_pos[k])
    x0 = plan.base_pos[k, 0] + target[0]
    x1 = plan.base_pos[k, 1] + target[1]
    z = 0.0
    for i in range(2):
        if w[i] > 0.0:
            n = hold_R[i, :, 2]
            p = hold_p[i]
            z += w[i] * (p[2] - (n[0] * (x0 - p[0]) + n[1] * (x1 - p[1])) / n[2])
    target[2] = z
    return target


@kernel
def footholds_step(k, kk, settings, plan_f, sensed_f, mem_f, start_f, nominal_f, out_buf,
                   own_off, first):  # pragma: no cover - compiled
    """One step of q_ref (module docstring): the contacts, the footholds, the DCM error and
    p_d, the legs, the ankle CoP loop, q̇_ref, the legs' yield (:mod:`.compliance`) and the swing
    leg's q̈ feed-forward. ``k`` the
    sample, ``kk`` = min(k, N − 2); ``own_off``: the own CoP loop is off in single support
    (P2 takes it); ``first``: the first step of an episode (the caller latched the feet and
    sensed the contacts; the foothold offset and the pelvis error start at their targets, the
    rates at the nominal). Returns whether the feed-forward acted (else q̈_ref = q̈0).

    The records come in as Numba's dispatcher types them fastest, and are named again here:
    ``settings`` the (1,) array holding the settings record ``st`` (an array is typed in
    0.3 µs, a record in 2), ``plan_f`` the arrays of :func:`pack_plan`, ``out_buf`` the
    (:data:`OUT_SIZE`,) array of :func:`out_views` (each array argument costs ≈ 0.1 µs to
    unbox), ``mem_f`` the arrays of :func:`memory_views`, ``sensed_f`` the fields of
    :class:`Sensed` with the model's arrays (:func:`~bipedrl.model.dynamics.model_views`) for
    its feet, ``start_f`` (a, [p, R] in one (6,) array, dz), ``nominal_f`` the fields of
    :class:`Nominal`, all plain tuples (a NamedTuple costs the dispatcher ≈ 0.4
    µs and 0.1 µs a field more than a tuple). ``out.q`` starts as a copy of q0."""
    st = settings[0]
    model, F, P, base_pos, base_quat, com, vcom = sensed_f
    foot_pos, foot_rot = model_feet(model)
    sensed = Sensed(foot_pos, foot_rot, F, P, base_pos, base_quat, com, vcom)
    plan, mem = plan_views(*plan_f), memory_views(*mem_f)
    a, pose, dz = start_f
    start = Start(a, pose[0:3], pose[3:6], dz)
    nominal, out = Nominal(*nominal_f), out_views(out_buf)
    for r in range(18):
        out.q[r] = nominal.q0[r]
    dt, omega = st.dt, st.omega
    if not first:
        sense_contacts(k, plan, sensed, mem, st)
    contact = mem.contact
    single = contact[0] != contact[1]
    gains = np.empty(2)
    if own_off and single:
        gains[0], gains[1] = 0.0, 0.0
    else:
        gains[0], gains[1] = st.k_cop_x, st.k_cop_y
    k_dcm = st.k_dcm_single if single else st.k_dcm_double
    R_base = quat_rot(sensed.base_quat)
    target = foothold_target(k, plan, mem)
    if first:
        for r in range(3):
            mem.offset[r] = target[r]
    p_pel, R_pel = pelvis_target(k, st, plan, mem, start, target)
    offset, xi_err, zmp0, p_d = mem.offset, out.xi_err, out.zmp0, out.p_d
    dto = dt * omega
    com = plan.com
    for r in range(2):
        xi0 = com[kk, r] + offset[r] + (com[kk + 1, r] - com[kk, r]) / dto
        xi_err[r] = (sensed.com[r] + sensed.vcom[r] / omega) - xi0  # the measured DCM − ξ_0
        zmp0[r] = plan.zmp[k, r] + offset[r]
        p_d[r] = zmp0[r] + k_dcm * xi_err[r]  # the desired ZMP q_ref asks of the ground
    p_swing = p_pel
    if st.pelvis_err_on:  # the swing leg hangs from the pelvis target + its low-passed error
        pelvis_err = mem.pelvis_err
        if first:
            for r in range(3):
                pelvis_err[r] = sensed.base_pos[r] - p_pel[r]
        if not (mem.late_on[0] or mem.late_on[1]):
            b = dt / st.swing_pelvis_tau
            for r in range(3):
                pelvis_err[r] += b * ((sensed.base_pos[r] - p_pel[r]) - pelvis_err[r])
        p_swing = p_pel + pelvis_err
    q = out.q
    leg = np.empty(6)
    leg_h = np.empty(6)
    pp_h = np.empty(3)
    for i in range(2):
        if contact[i]:
            p_t, R_t = held_target(i, k, plan, mem, st)
            pp, Rp = p_pel, R_pel
            for r in range(4):
                mem.step_adj[i, r] = 0.0
        else:  # hung from the measured pelvis orientation
            p_t, R_t = swing_target(i, k, plan, sensed, mem, st, xi_err)
            pp, Rp = p_swing, R_base
        ank = p_t + st.ankle_h * R_t[:, 2]
        dq_dz = out.dq_dz[i]
        for r in range(6):
            dq_dz[r] = 0.0
        if leg_kernel(plan.hips[i], Rp, pp, ank, R_t, st.L1, st.L2, st.L3, leg):
            for r in range(6):
                q[6 * i + r] = leg[r]
            if st.yield_on:  # the leg for its pelvis target raised by h = 10 µm
                for r in range(3):
                    pp_h[r] = pp[r]
                pp_h[2] += 1e-5
                if leg_kernel(plan.hips[i], Rp, pp_h, ank, R_t, st.L1, st.L2, st.L3, leg_h):
                    for r in range(6):
                        dq_dz[r] = (leg_h[r] - leg[r]) / 1e-5
    ankle = mem.ankle  # the ankle references' corrections [foot, pitch / roll], rad
    ankle_cop_loop(sensed.F, sensed.P, plan.F0[k], contact, xi_err, gains, k_dcm, st, ankle)
    q[4] += ankle[0, 0]
    q[10] += ankle[1, 0]
    q[5] += ankle[0, 1]
    q[11] += ankle[1, 1]
    beta = dt / (st.qd_filter + dt)
    q0, qd, qd_mod, mod_prev = nominal.q0, out.qd, mem.qd_mod, mem.mod_prev
    for r in range(18):
        mod = q[r] - q0[r]
        if not first:
            qd_mod[r] += beta * ((mod - mod_prev[r]) / dt - qd_mod[r])
        mod_prev[r] = mod
        qd[r] = nominal.dq0[r] + qd_mod[r]
    ys = mem.yield_s
    if st.yield_on:  # each leg's yield (``leg_damper``), after q̇_ref's rate of q_ref − q0
        leg_yield(sensed.F, plan.F0_sum[k], ys, st, first)
        for i in range(2):
            for r in range(6):
                g = out.dq_dz[i, r]
                q[6 * i + r] += g * ys[1 + i]
                qd[6 * i + r] += g * ys[3 + i]
    acted = False
    qdd = out.qdd
    if st.swing_qdd:  # the swing leg's q̈ of its modification
        qdd_filter(mem.qd_mod, mem.qd_mod_prev, mem.qdd_mod, st.qdd_beta, dt, first)
        swing_age = mem.swing_age
        for i in range(2):
            swing_age[i] = 0 if contact[i] else swing_age[i] + 1
            if swing_age[i] > st.qdd_settle and not mem.late_on[i] and plan.swing_nom[k] == i:
                if not acted:
                    acted = True
                    for r in range(18):
                        qdd[r] = nominal.ddq0[r]
                for r in range(6 * i, 6 * i + 6):
                    qdd[r] += mem.qdd_mod[r]
    if st.yield_on:
        if not acted:
            acted = True
            for r in range(18):
                qdd[r] = nominal.ddq0[r]
        for i in range(2):
            for r in range(6):
                qdd[6 * i + r] += out.dq_dz[i, r] * ys[5 + i]
    return acted


__all__ = ["MEMORY_FLOATS", "OUT_SIZE", "Memory", "Nominal", "Out", "Plan", "Sensed", "Start",
           "footholds_step", "memory_views", "out_views", "pack_plan", "plan_views",
           "qdd_filter"]
