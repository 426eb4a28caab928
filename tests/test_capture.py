"""The capture step of q_ref (issue 27, the next footstep adapted;
:func:`bipedrl.control.qref.targets.capture_shift`): no DCM error leaves the plan's landing,
a forward DCM error moves the landing forward, bounded, a lateral one never crosses the legs;
and the compiled step with it on is its numpy form to the bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from reference_kernels import NumpyFootholdQRef

from bipedrl.control.qref.footholds import swing_bounds
from bipedrl.control.qref.settings import CaptureConfig
from bipedrl.control.qref.targets import capture_shift


def _qref(tmp_path, **capture):
    """The flat walk's footholds q_ref with the capture step set by ``capture``: (q_ref, its
    settings record, a sample k in the middle of a swing, the swing foot i)."""
    from bipedrl.config import compose
    from bipedrl.experiment.build import build

    cfg = compose(["experiment=flat_walk", "controller=hybrid"]).validate()
    qr = build(cfg, tmp_path).controller.qref
    capture.setdefault("gain", 1.0)
    qr.cfg = dataclasses.replace(qr.cfg, capture=CaptureConfig(on=True, **capture))
    st = qr._kernel_record()
    swings = np.flatnonzero(qr._swing_nom >= 0)
    k = int(swings[len(swings) // 2])  # a steady step's swing
    lo, td = int(qr._swing_lo[k]), int(qr._swing_td[k])
    k = (lo + td) // 2
    return qr, st, k, int(qr._swing_nom[k])


def _shift(qr, st, k, i, xi_err, steps=2000):
    """The capture step's move of foot i's target at sample k after ``steps`` control steps
    with the DCM error ``xi_err`` (the rate limit and the low-pass settled), m."""
    qr.step_adj[:] = 0.0
    xi = np.asarray(xi_err, float)
    mem = qr._memory()
    d = np.zeros(3)
    for _ in range(steps):
        d = capture_shift(i, k, qr._plan, mem, st, xi, np.eye(3))
    return d


def test_swing_bounds_are_each_swing_s_first_and_after_last_sample() -> None:
    swing = np.array([-1, 0, 0, 0, -1, -1, 1, 1, -1])
    lo, td = swing_bounds(swing)
    assert lo.tolist() == [-1, 1, 1, 1, -1, -1, 6, 6, -1]
    assert td.tolist() == [-1, 4, 4, 4, -1, -1, 8, 8, -1]


def test_no_dcm_error_leaves_the_planned_landing(tmp_path) -> None:
    """ξ = ξ_0 (a re-plan from the nominal state): the landing target is the plan's, exactly;
    so is an error the ankle holds (inside ``ankle_reach``)."""
    qr, st, k, i = _qref(tmp_path)
    assert np.array_equal(_shift(qr, st, k, i, [0.0, 0.0]), np.zeros(3))
    assert np.array_equal(_shift(qr, st, k, i, [0.029, -0.019]), np.zeros(3))


def test_a_forward_dcm_error_moves_the_landing_forward_bounded(tmp_path) -> None:
    """A DCM ahead of the plan moves the landing forward by the error beyond the ankle's reach
    grown by e^{ω T} (times the swing's weight), never beyond ``max_dx``; behind, backward."""
    qr, st, k, i = _qref(tmp_path, max_dx=0.1)
    lo, td = int(qr._swing_lo[k]), int(qr._swing_td[k])
    s = (k - lo) / (td - lo)
    w = s * s * (3.0 - 2.0 * s)
    grow = np.exp(qr.omega * (td - k) * qr.dt)
    small = _shift(qr, st, k, i, [0.035, 0.0])
    assert small[0] == pytest.approx(w * 0.005 * grow, rel=1e-6)
    assert small[0] > 0.0 and small[1] == 0.0 and small[2] == 0.0
    big = _shift(qr, st, k, i, [0.5, 0.0])
    assert big[0] == pytest.approx(w * 0.1, rel=1e-6)  # the bound
    back = _shift(qr, st, k, i, [-0.5, 0.0])
    assert back[0] == pytest.approx(-w * 0.1, rel=1e-6)


def test_a_lateral_dcm_error_never_crosses_the_legs(tmp_path) -> None:
    """An error toward the support side narrows the step to ``min_width`` at most; one toward
    the swing side widens it up to ``max_dy``."""
    qr, st, k, i = _qref(tmp_path, min_width=0.15, max_dy=0.08)
    j = 1 - i
    fp = qr.gait.foot_pos[int(qr._swing_td[k])]
    rel_y = fp[i, 1] - fp[j, 1]  # the plan's width, ± by the side of the swing foot
    side = np.sign(rel_y)
    lo, td = int(qr._swing_lo[k]), int(qr._swing_td[k])
    s = (k - lo) / (td - lo)
    w = s * s * (3.0 - 2.0 * s)
    inward = _shift(qr, st, k, i, [0.0, -side * 0.5])
    assert side * inward[1] == pytest.approx(-w * (abs(rel_y) - 0.15), rel=1e-6)
    outward = _shift(qr, st, k, i, [0.0, side * 0.5])
    assert side * outward[1] == pytest.approx(w * 0.08, rel=1e-6)


def test_the_move_follows_its_aim_at_the_bounded_speed(tmp_path) -> None:
    """A jump of the DCM error moves the landing's aim at most ``speed`` per second."""
    qr, st, k, i = _qref(tmp_path, speed=0.5)
    _shift(qr, st, k, i, [0.5, 0.0], steps=10)
    assert qr.step_adj[i, 2] == pytest.approx(10 * 0.5 * qr.dt)


def test_compiled_step_with_the_capture_step_is_the_numpy_step_bit_for_bit(tmp_path) -> None:
    """The flat walk's first steps with the capture step on (``gain`` 1) and the ankle's reach
    set to 0 (so that the walk's own DCM error moves its landings): the compiled step and its numpy
    form give the same q_ref and the same run, to the bit, and the capture step moved the
    landings."""
    from test_qref import _built, _loop

    over = ("experiment=flat_walk", "controller=hybrid", "controller.stabilizer.capture.on=true",
            "controller.stabilizer.capture.ankle_reach=[0.0,0.0]",
            "controller.stabilizer.capture.gain=1.0")
    refs: dict[bool, np.ndarray] = {}
    moved = {}
    for compiled in (False, True):
        cfg, b = _built(tmp_path / str(compiled), *over)
        if not compiled:
            b.controller.qref.__class__ = NumpyFootholdQRef
        rows: list[np.ndarray] = []
        adj: list[float] = []

        def each(k, s, ctrl, rows=rows, adj=adj):
            r, qr = ctrl.ref, ctrl.qref
            rows.append(np.concatenate([r.q0, r.dq0, r.zmp0, qr.p_d, qr.xi_err,
                                        qr.step_adj.ravel(), qr.offset, s.q, s.base_pos]))
            adj.append(float(np.abs(qr.step_adj).max()))

        _loop(cfg, b, 4400, each)
        refs[compiled] = np.array(rows)
        moved[compiled] = max(adj)
    assert np.array_equal(refs[False], refs[True])
    assert moved[True] > 0.002
