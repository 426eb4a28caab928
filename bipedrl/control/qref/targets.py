"""q_ref's targets: where each foot is aimed and the leg angles that put it there.

* a **held** foot (in sensed contact) stays where it touched down, lowered by the deflection its
  pad will have under the nominal load (minus the one it had when it was latched: the body stays
  level while the weight moves from pad to pad; without it the weight shift rolled the trunk
  ≈ 10 mrad), and displaced along the ground normal by P3's correction (``p3_dz``);
* a **swing** foot follows its planned path relative to the support sole, in the ground frame
  under the support foot (the support sole's held orientation), raised by the support pad's
  measured deflection — the support sole sits that far below the ground surface (aimed at the
  sole instead, the tangential landing of the plan arrived 46 ms early and bounced). A foot
  still in the air at the end of its nominal swing descends along the ground normal at
  ``descent_speed``; one that lands early stops (it is held). With the capture step
  (``capture.on``, :func:`capture_shift`) its landing place is moved, in the support sole's
  ground plane, by the DCM error the support ankle cannot hold;
* the leg angles by the analytic leg IK (:func:`~bipedrl.gait.ik.leg_ik`) of a pelvis pose and
  a foot pose (:func:`leg_kernel`; its numpy form ``tests/reference_kernels.leg_angles``).

The small rotations the compiled step needs (:func:`exp3`, :func:`quat_rot`) are Pinocchio's
and Eigen's operations in their order (tested bit for bit)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from bipedrl.control.qref.contacts import pad_sink
from bipedrl.jit import kernel

ANKLE_PITCH = (4, 10)
"""URDF indices of the left and right ankle pitch joints."""
ANKLE_ROLL = (5, 11)
"""URDF indices of the left and right ankle roll joints."""


@kernel
def ik_kernel(hx, hy, hz, fx, fy, fz, L1, L2, L3, out):  # pragma: no cover - compiled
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
def leg_kernel(hip, R_p, p_p, ankle, R_f, L1, L2, L3, out):  # pragma: no cover - compiled
    """(6,) leg joint angles into ``out`` placing the foot frame (ankle-roll axis) at ``ankle``
    with the orientation ``R_f`` (world) under a pelvis at (``p_p``, ``R_p``): the analytic IK
    of the foot parallel to the pelvis, then the foot's tilt relative to the pelvis added at
    the ankle pitch and roll (the position exact, the orientation first order in the tilt and
    the hip roll: tested against the forward kinematics); False if unreachable."""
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
        if not ik_kernel(hip[0], hip[1], hip[2], tx, ty, tz, L1, L2, L3, out):
            return False
        c, s = math.cos(out[0]), math.sin(out[0])
        tx, ty, tz = foot[0] - sx, foot[1] + s * sz, foot[2] - c * sz
    if not ik_kernel(hip[0], hip[1], hip[2], tx, ty, tz, L1, L2, L3, out):
        return False
    out[4] += pitch
    out[5] += roll
    return True


def quat_matrix(q) -> np.ndarray:
    """(3, 3) rotation of a quaternion (x, y, z, w), by Pinocchio (one C++ call)."""
    return pin.Quaternion(float(q[3]), float(q[0]), float(q[1]), float(q[2])).toRotationMatrix()


_TAYLOR_3 = float(np.finfo(float).eps ** 0.25)
"""Pinocchio's ``TaylorSeriesExpansion<double>::precision<3>()``: below this angle its ``exp3``
takes the Taylor forms."""


@kernel
def exp3(v):  # pragma: no cover - compiled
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
def quat_rot(quat):  # pragma: no cover - compiled
    """(3, 3) rotation of a quaternion (x, y, z, w): :func:`quat_matrix` (Eigen's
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
def held_target(i, k, plan, mem, st):  # pragma: no cover - compiled
    """(p (3,), R (3, 3)) world sole pose of held foot i at sample k (module docstring)."""
    R_t = mem.hold_R[i]
    n_i = R_t[:, 2]
    p_t = mem.hold_p[i].copy()
    s = pad_sink(plan.F0[k, i], st.pad_k, st.pad_thickness) - mem.hold_delta[i]
    for r in range(3):
        p_t[r] -= s * n_i[r]
    for r in range(3):
        p_t[r] += mem.p3_dz[i] * n_i[r]
    return p_t, R_t


@kernel
def dead_zone(e, reach):  # pragma: no cover - compiled
    """The part of ``e`` beyond ±``reach`` (0 inside), same unit."""
    if e > reach:
        return e - reach
    if e < -reach:
        return e + reach
    return 0.0


@kernel
def capture_shift(i, k, plan, mem, st, xi_err, Rg):  # pragma: no cover - compiled
    """(3,) world move of swing foot i's target at sample k of its nominal swing (the capture
    step, :class:`~bipedrl.control.qref.settings.CaptureConfig`), in the ground plane ``Rg``
    of the support sole. The DCM error ``xi_err`` (2,) in that frame, beyond what the ankle
    holds (``ankle_reach`` = Δp), grown to the nominal touch-down T ahead as the LIPM grows it
    with the CoP held at Δp: (ξ − ξ_0 − Δp) e^{ω T}; times ``gain``, bounded by ``max_dx``,
    ``max_dy`` and, laterally, ``min_width`` from the support sole; followed at most at
    ``speed`` until the swing's progress s reaches ``freeze`` (then held), low-passed (``tau``)
    in ``mem.step_adj[i]``, and weighted by 3s² − 2s³ (0 at lift-off: the foot leaves from
    where it stands)."""
    j = 1 - i
    n = plan.swing_nom.shape[0]
    lo, td = plan.swing_lo[k], plan.swing_td[k]
    kt = min(td, n - 1)
    grow = math.exp(st.omega * ((td - k) * st.dt))
    ex = Rg[0, 0] * xi_err[0] + Rg[1, 0] * xi_err[1]  # in the ground frame under the support
    ey = Rg[0, 1] * xi_err[0] + Rg[1, 1] * xi_err[1]
    dx = st.cap_gain * (grow * dead_zone(ex, st.cap_reach_x))
    dy = st.cap_gain * (grow * dead_zone(ey, st.cap_reach_y))
    dx = min(st.cap_max_dx, max(-st.cap_max_dx, dx))
    dy = min(st.cap_max_dy, max(-st.cap_max_dy, dy))
    # the nominal landing's lateral place in the support sole's frame: no closer than
    # min_width (or the plan's own width, if narrower), on its own side
    Rj = plan.R_feet[kt, j]
    fp = plan.foot_pos[kt]
    rel_y = (Rj[0, 1] * (fp[i, 0] - fp[j, 0]) + Rj[1, 1] * (fp[i, 1] - fp[j, 1])) \
        + Rj[2, 1] * (fp[i, 2] - fp[j, 2])
    side = 1.0 if rel_y >= 0.0 else -1.0
    width = min(st.cap_min_width, side * rel_y)
    if side * (rel_y + dy) < width:
        dy = side * width - rel_y
    s = (k - lo) / (td - lo)
    a = mem.step_adj[i]  # [x, y] low-passed, [x, y] rate-limited
    if s < st.cap_freeze:  # the aim, held late in the swing
        v = st.cap_speed * st.dt
        a[2] += min(v, max(-v, dx - a[2]))
        a[3] += min(v, max(-v, dy - a[3]))
    a[0] += st.cap_beta * (a[2] - a[0])
    a[1] += st.cap_beta * (a[3] - a[1])
    w = s * s * (3.0 - 2.0 * s)
    out = np.empty(3)
    for r in range(3):
        out[r] = w * (a[0] * Rg[r, 0] + a[1] * Rg[r, 1])
    return out


@kernel
def swing_target(i, k, plan, sensed, mem, st, xi_err):  # pragma: no cover - compiled
    """(p (3,), R (3, 3)) world sole pose of swing foot i at sample k (module docstring); marks
    the foot as swung in its nominal swing (there moved by the capture step, ``xi_err`` (2,)
    the measured DCM − ξ_0, m), and runs its late descent past it."""
    j = 1 - i
    Rg = mem.hold_R[j]  # the support sole lies on the ground
    fp = plan.foot_pos[k]
    Rj = plan.R_feet[k, j]
    rel = np.dot(Rj.T, fp[i] - fp[j])  # in the nominal support sole's frame
    R_rel = np.dot(Rj.T, plan.R_feet[k, i])
    dj = pad_sink(sensed.F[j], st.pad_k, st.pad_thickness)
    p_t = (mem.sole_f[j] + dj * Rg[:, 2]) + np.dot(Rg, rel)
    R_t = np.dot(Rg, R_rel)
    if plan.swing_nom[k] == i:
        mem.swung[i] = True
        if st.cap_on:
            p_t = p_t + capture_shift(i, k, plan, mem, st, xi_err, Rg)
    elif mem.swung[i]:  # its nominal swing is over: descend until it lands
        if not mem.late_on[i]:
            mem.late_on[i] = True
            mem.late_p[i] = p_t
            if st.cap_on:  # from the capture step's last place
                a = mem.step_adj[i]
                for r in range(3):
                    mem.late_p[i, r] += a[0] * Rg[r, 0] + a[1] * Rg[r, 1]
            mem.descent[i] = 0.0
        mem.descent[i] += st.descent_speed * st.dt
        p_t = mem.late_p[i] - mem.descent[i] * Rg[:, 2]
    return p_t, R_t


__all__ = ["ANKLE_PITCH", "ANKLE_ROLL", "capture_shift", "dead_zone", "exp3", "held_target",
           "ik_kernel", "leg_kernel", "quat_matrix", "quat_rot", "swing_target"]
