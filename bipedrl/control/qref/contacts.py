"""q_ref's sensed contacts (compiled): the debounced touch-down / lift-off of each foot from
its sole forces, the latch of a foot where it touched down, the pad's static deflection, and
``reland_load`` (a foot the plan loads that lost its contact is sent back down).

Its numpy form is ``tests/reference_kernels.NumpyFootholdQRef``'s ``_contacts`` / ``_latch`` /
``_reland``; the records read here (``plan``, ``sensed``, ``mem``, ``st``) are those of
:mod:`.kernel`."""

from __future__ import annotations

import numpy as np

from bipedrl.jit import kernel


@kernel
def pad_sink(F, k, t):  # pragma: no cover - compiled
    """Mean static deflection of a sole's four pads under corner forces F (4,) N, m: the pad
    law k δ / (1 − δ / t) = F of each corner (``k`` N/m, thickness ``t`` m), averaged."""
    d = 0.0
    for j in range(F.shape[0]):
        f = max(F[j], 0.0)
        d += f / (k + f / t)
    return d / F.shape[0]


@kernel
def plan_loads_foot(k, i, plan, swung, load):  # pragma: no cover - compiled
    """Foot i is one the plan loads at sample k: in its double support, with a nominal load
    above ``load`` N (> 0; 0 = the rule is off: False), not falling (not unloading for a
    lift-off), and landed since its last swing."""
    F0_sum = plan.F0_sum
    return (load > 0.0 and plan.swing_nom[k] == -1 and F0_sum[k, i] > load
            and F0_sum[k, i] >= F0_sum[max(k - 1, 0), i] and not swung[i])


@kernel
def sense_contacts(k, plan, sensed, mem, st):  # pragma: no cover - compiled
    """The sensing before q_ref's step, in place: the measured soles and their low-passed
    ``mem.sole_f``, the debounced contacts (``mem.contact``, ``mem.counts``: the detector's
    arrays) with the latch of a foot that touched down, and ``reland_load``. Each operation is
    the numpy form's, in its order (a sole's force sum left to right, as numpy sums four
    numbers)."""
    ankle_h, b_sole, on, off = st.ankle_h, st.b_sole, st.on, st.off
    debounce, lo, reland = st.debounce, st.liftoff_swing, st.reland_load
    foot_pos, foot_rot, F = sensed.foot_pos, sensed.foot_rot, sensed.F
    contact, count, sole_f = mem.contact, mem.counts, mem.sole_f
    hold_p, hold_R, swung = mem.hold_p, mem.hold_R, mem.swung
    swing_nom = plan.swing_nom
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
        if contact[i]:  # touched down: latched where it is
            o = 1 - i
            for r in range(3):
                hold_p[i, r] = p[i, r]
                for c in range(3):
                    hold_R[i, r, c] = hold_R[o, r, c] if contact[o] else foot_rot[i, r, c]
            mem.hold_delta[i] = pad_sink(F[i], st.pad_k, st.pad_thickness)
            # late by more than latch_tolerance (its late descent longer)
            mem.off_plan[i] = mem.late_on[i] and mem.descent[i] > st.late_tol
            mem.late_on[i] = False
            swung[i] = False
        else:  # lifted off: its swing starts from its own level (``lift_level``)
            mem.lift_new[i] = True
    for i in range(2):  # reland_load: sent back down
        if not contact[i] and plan_loads_foot(k, i, plan, swung, reland):
            swung[i] = True


__all__ = ["pad_sink", "plan_loads_foot", "sense_contacts"]
