"""The compiled kernels of the 1 kHz loop (:mod:`bipedrl.jit`) against their numpy forms.

The pad kernel is checked in ``test_footpad.py`` (against ``pad_forces_vectorised``); here:
corner kinematics, the computed-torque law P1, the model update's glue and the metrics row.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
import reference_kernels
from reference_kernels import classify, corner_kinematics_reference, moment_deviation

from bipedrl.balance.support import SupportDetector
from bipedrl.control.tracking import ComputedTorque
from bipedrl.model.dynamics import RobotModel
from bipedrl.recording.columns import COL, N_METRICS, PHASES, SUPPORTS
from bipedrl.robot.frames import quat_to_matrix
from bipedrl.robot.joints import paper_to_urdf
from bipedrl.sim.biped import _corner_kernel
from bipedrl.state import Reference, State

RNG = np.random.default_rng(7)


def _unit_quats(n: int) -> np.ndarray:
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _random_state() -> State:
    q = RNG.uniform(-0.4, 0.4, 18)
    return State(t=0.123, q=q, dq=RNG.normal(size=18), base_pos=RNG.normal(size=3),
                 base_quat=_unit_quats(1)[0] * 1.001,  # the model normalizes it
                 base_lin_vel=RNG.normal(size=3), base_ang_vel=RNG.normal(size=3),
                 sole_forces=RNG.uniform(0, 300, (2, 4)),
                 corner_points=RNG.normal(size=(2, 4, 3)),
                 corner_forces=RNG.normal(0, 100, (2, 4, 3)), support="left")


def _reference() -> Reference:
    return Reference(q0=RNG.uniform(-0.4, 0.4, 18), dq0=RNG.normal(size=18),
                     ddq0=RNG.normal(size=18), zmp0=RNG.normal(size=2))


@pytest.mark.parametrize("trial", range(5))
def test_corner_kernel_matches_numpy(trial: int) -> None:
    kin, quat, corners = RNG.normal(size=(8, 3)), _unit_quats(2), RNG.normal(size=(4, 3))
    # the feet's link states as PyBullet returns them: [0] COM, [4] frame origin, [5] the
    # orientation, [6] COM velocity, [7] angular velocity ([1]-[3] are not read)
    fl, fr = (tuple(tuple(x.tolist()) for x in (kin[2 + s], quat[s], kin[2 + s], quat[s],
                                                kin[s], quat[s], kin[4 + s], kin[6 + s]))
              for s in (0, 1))
    p, v = np.empty((2, 4, 3)), np.empty((2, 4, 3))
    _corner_kernel(fl, fr, corners, p, v)
    p_ref, v_ref = corner_kinematics_reference(kin, quat, corners)
    assert np.abs(p - p_ref).max() < 1e-12
    assert np.abs(v - v_ref).max() < 1e-12


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel()


def test_model_update_glue(model: RobotModel) -> None:
    """q_pin, v_pin from the compiled glue = the documented conventions (v_loc = Rᵀ v)."""
    s = _random_state()
    model.update(s)
    quat = s.base_quat / np.linalg.norm(s.base_quat)
    R = quat_to_matrix(quat)
    assert np.allclose(model.q_pin, np.r_[s.base_pos, quat, s.q], atol=1e-15)
    assert np.allclose(model.v_pin, np.r_[R.T @ s.base_lin_vel, R.T @ s.base_ang_vel, s.dq],
                       atol=1e-14)
    assert np.array_equal(model.M, model.M.T)
    assert np.all(np.linalg.eigvalsh(model.M) > 0)


def test_model_store_is_pinocchio_s_results(model: RobotModel) -> None:
    """The model update's one compiled copy (``_store``): M the symmetric form of crba's upper
    triangle, h = nonLinearEffects, the feet's placements and LOCAL Jacobians, all bit for
    bit the arrays Pinocchio returns (computed again here on the same data)."""
    import pinocchio as pin

    s = _random_state()
    model.update(s)
    m, d = model.model, pin.Data(model.model)
    q, v = model.q_pin, model.v_pin
    upper = np.triu(pin.crba(m, d, q, pin.Convention.WORLD))
    assert np.array_equal(model.M, upper + np.triu(upper, 1).T)
    assert np.array_equal(model.h, pin.nonLinearEffects(m, d, q, v))
    for k, jid in enumerate(model.foot_joint_ids):
        assert np.array_equal(model.foot_pos[k], d.oMi[jid].translation)
        assert np.array_equal(model.foot_rot[k], d.oMi[jid].rotation)
        assert np.array_equal(model.J_feet_local[k],
                              pin.getJointJacobian(m, d, jid, pin.ReferenceFrame.LOCAL))


def test_foot_normal_force_is_numpy_s_sum_bit_for_bit() -> None:
    """``State.foot_normal_force`` in Python floats = ``sole_forces.sum(axis=1)`` to the bit,
    signed zeros included."""
    s = _random_state()
    for trial in range(2000):
        f = RNG.normal(0, 1, (2, 4)) * 10.0 ** RNG.uniform(-3, 4, (2, 4))
        f[RNG.random((2, 4)) < 0.2 * (trial % 3)] = -0.0 if trial % 2 else 0.0
        s.sole_forces = f
        assert s.foot_normal_force().tobytes() == f.sum(axis=1).tobytes()


def test_model_live_views(model: RobotModel) -> None:
    """The feet's placements and the COM velocity read through the views kept at construction
    are this update's, not the first one's."""
    import pinocchio as pin

    for _ in range(2):
        model.update(_random_state())
        for k, jid in enumerate(model.foot_joint_ids):
            assert np.array_equal(model.foot_pos[k], model.data.oMi[jid].translation)
            assert np.array_equal(model.foot_rot[k], model.data.oMi[jid].rotation)
        com = pin.centerOfMass(model.model, model.data, pin.KinematicLevel.VELOCITY, False)
        assert np.array_equal(com, model.data.com[0])
        assert np.array_equal(model.vcom, model.data.vcom[0])
        assert np.abs(model.vcom).max() > 0.0


@pytest.mark.parametrize("trial", range(3))
def test_p1_kernel_matches_numpy(model: RobotModel, trial: int) -> None:
    ct = ComputedTorque(model, RNG.uniform(100, 1600, 18), RNG.uniform(20, 80, 18))
    s, ref = _random_state(), _reference()
    tau = ct.torques(s, ref)
    qdd, a_b = ct.qdd_cmd.copy(), ct.a_base.copy()
    tau_ref = reference_kernels.p1_torques(ct, s, ref)
    scale = np.abs(tau_ref).max()
    assert np.abs(tau - tau_ref).max() < 1e-10 * scale
    assert np.abs(qdd - ct.qdd_cmd).max() < 1e-12 * np.abs(qdd).max()
    assert np.abs(a_b - ct.a_base).max() < 1e-10 * np.abs(a_b).max()
    # and the law itself: the base rows of M v̇ + h = S τ + Jᵀf hold with v̇ = [a_b; q̈_cmd]
    gen = model.M @ np.r_[a_b, qdd] + model.h - model.contact_generalized_force(s.corner_forces)
    assert np.abs(gen[:6]).max() < 1e-9 * np.abs(gen).max()
    assert np.abs(gen[6:] - tau).max() < 1e-9 * np.abs(gen).max()


def test_record_step_matches_fill_row() -> None:
    from bipedrl.experiment.run import Measured, Tracked, _record_step

    s, ref = _random_state(), _reference()
    tau = RNG.normal(0, 300, 18)
    lim = np.full(18, 250.0)
    perm = paper_to_urdf("right")
    signals = (0.0, 0.1, -0.2, 0.3)
    ref0 = _reference()  # the nominal reference when ref is a q_ref (modified), else ref itself
    s.corner_forces[1, :, 0] = -0.0  # a foot in the air: numpy's sum of −0.0 is +0.0
    meas = Measured(s.base_pos, s.base_quat, s.sole_forces, s.corner_points, s.corner_forces,
                    s.q, s.dq)
    p_d = np.array([0.01, -0.02])  # q_ref's desired ZMP (recorded with a q_ref only)
    for modified in (False, True):
        nominal = ref0 if modified else ref
        row = np.full(N_METRICS, np.nan)
        tau_sat = np.empty(18)
        finite = _record_step(row, tau_sat, s.t, 2, PHASES.index("ssp"),
                              SUPPORTS.index(s.support), meas, signals, tau, lim,
                              Tracked(ref.q0, ref.dq0, ref.zmp0, nominal.q0,
                                      p_d if modified else np.full(2, np.nan)),
                              perm, modified, 1.25)
        assert finite
        assert np.array_equal(tau_sat, np.clip(tau, -lim, lim))
        want = np.full(N_METRICS, np.nan)
        nsat = int(np.count_nonzero(np.abs(tau) > lim))
        reference_kernels.fill_row(want, s, ref, tau_sat, nsat, 2, "ssp", perm, signals[1:],
                                   ref0 if modified else None, p_d if modified else None, 1.25)
        assert np.array_equal(np.isnan(row), np.isnan(want))
        assert np.allclose(row, want, equal_nan=True, rtol=0, atol=1e-12)
        fw = slice(COL["Fx_left"], COL["Fx_left"] + 6)  # the sums to the bit, signed zeros too
        assert np.array_equal(row[fw], want[fw]) and np.array_equal(np.signbit(row[fw]),
                                                                    np.signbit(want[fw]))
    tau[3] = np.nan
    assert not _record_step(row, np.empty(18), s.t, 2, 1, 1, meas, signals, tau, lim,
                            Tracked(ref.q0, ref.dq0, ref.zmp0, ref.q0, p_d), perm, False, 0.0)


def test_support_detector_hysteresis() -> None:
    d = SupportDetector(on=50.0, off=20.0)
    seq = [(100, 100, "double"), (30, 100, "double"), (10, 100, "right"), (40, 100, "right"),
           (60, 100, "double"), (60, 10, "left"), (0, 0, "none")]
    for fl, fr, want in seq:
        assert d.update(np.array([fl, fr], float)) == want
        assert classify(d.contact) == want


def test_compensator_inputs_match_numpy() -> None:
    from bipedrl.balance.zmp import zmp_world
    from bipedrl.control.compensator.term import _inputs

    s, ref = _random_state(), _reference()
    dM, track = np.empty(2), np.empty(2)
    err = _inputs(s.sole_forces, s.corner_points, ref.zmp0, s.q, ref.q0, s.dq, ref.dq0, dM,
                  track)
    assert err == pytest.approx(
        float(np.hypot(*(zmp_world(s.corner_points, s.sole_forces) - ref.zmp0))), rel=1e-12)
    assert np.allclose(dM, moment_deviation(s.sole_forces, s.corner_points, ref.zmp0),
                       rtol=1e-12, atol=1e-9)
    rms = [np.sqrt(np.mean((s.q - ref.q0) ** 2)), np.sqrt(np.mean((s.dq - ref.dq0) ** 2))]
    assert np.allclose(track, rms, rtol=1e-12)
    s.sole_forces[:] = 0.0
    assert np.isnan(_inputs(s.sole_forces, s.corner_points, ref.zmp0, s.q, ref.q0, s.dq,
                            ref.dq0, dM, track))


def _garic_pair(seed: int, **kw):
    from bipedrl.control.compensator.garic import GaricCompensator
    from bipedrl.control.compensator.settings import GaricConfig

    cfg = GaricConfig(update_every=1, rule_base="zero", lr_antecedent=0.01, p_max=30.0, **kw)
    fast = GaricCompensator(cfg, seed=seed)
    ref = GaricCompensator(cfg, seed=seed)
    ref._learn = functools.partial(reference_kernels.garic_learn, ref)  # type: ignore[method-assign]
    ref._act = functools.partial(reference_kernels.garic_act, ref)  # type: ignore[method-assign]
    return fast, ref


@pytest.mark.parametrize("update_every", [1, 7])
def test_garic_kernels_match_numpy(update_every: int) -> None:
    """The compiled learner step (ASN, eligibility, TD(λ) of critic and actor) follows its numpy
    form over 600 steps of learning, ticks, episode ends and a fall."""
    fast, ref = _garic_pair(5)
    for c in (fast, ref):
        c.config.update_every = update_every
    rng = np.random.default_rng(3)
    for k in range(600):
        dM, e, R = rng.normal(0, 15, 2), np.abs(rng.normal(0, 0.05, 2)), float(rng.random() < 0.5)
        a, b = fast.step(dM, e, R), ref.step(dM, e, R)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
        assert fast.R_hat == pytest.approx(ref.R_hat, rel=1e-9, abs=1e-12)
        assert fast.sigma == pytest.approx(ref.sigma, rel=1e-9, abs=1e-12)
        if k % 200 == 199:  # an episode end (the last one a fall), then a new episode
            for c in (fast, ref):
                c.end_episode(e, fell=k == 599)
                c.reset_episode()
    for name in ("anfis.consequents", "anfis.centres", "aen.A", "aen.B", "aen.C"):
        np.testing.assert_allclose(fast.state_dict()[name],
                                   ref.state_dict()[name], rtol=1e-9, atol=1e-12)
    assert np.abs(fast.state_dict()["anfis.consequents"]).max() > 0.0  # it learnt


def test_impact_wrench_in_floats_is_numpy_s_bit_for_bit() -> None:
    """P3's sole wrench and cross product in Python floats are numpy's (np.cross, the sums over
    the corners), to the bit and to the sign of a zero (a foot in the air)."""
    from bipedrl.control.impact import _cross, _norm, _wrench

    for trial in range(500):
        r, f = RNG.normal(size=(4, 3)), RNG.normal(0, 100, (4, 3))
        if trial % 5 == 0:
            f[:] = -0.0
        w = _wrench(r, f)
        want = np.concatenate([f.sum(axis=0), np.cross(r, f).sum(axis=0)])
        assert np.array_equal(w, want) and np.array_equal(np.signbit(w), np.signbit(want))
        c, want = np.array(_cross(r[0].tolist(), f[1].tolist())), np.cross(r[0], f[1])
        assert np.array_equal(c, want) and np.array_equal(np.signbit(c), np.signbit(want))
        assert _norm(f[:, 1]) == float(np.linalg.norm(f[:, 1]))  # (clamp_wrench's, strided too)
        assert _norm(w[3:]) == float(np.linalg.norm(w[3:]))


def test_one_foot_jacobian_is_that_of_both(model: RobotModel) -> None:
    model.update(_random_state())
    J = model.J_feet
    assert all(np.array_equal(model.J_foot(i), J[i]) for i in (0, 1))
