"""The footholds q_ref (Sect. 4.4, issue 11; :mod:`bipedrl.control.qref`): its leg IK
against the forward kinematics, the DCM feedback and the ankle CoP loop's directions, a held
foot that keeps its pose, the hybrid walk, and a landing into a 2 cm pit."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from reference_kernels import (
    NumpyFootholdQRef,
    ankle_loop,
    centre_of_pressure,
    cop_control,
    leg_angles,
    tilt,
)

from bipedrl.gait.ik import hip_offsets
from bipedrl.model.dynamics import RobotModel
from bipedrl.robot.joints import URDF_JOINTS


@pytest.fixture(scope="module")
def model() -> RobotModel:
    return RobotModel()


def _rot(roll: float, pitch: float, yaw: float = 0.0) -> np.ndarray:
    return pin.rpy.rpyToMatrix(roll, pitch, yaw)


@pytest.mark.parametrize("roll, pitch", [(0.0, 0.0), (0.03, -0.05), (-0.02, 0.04)])
def test_tilt_of_known_rotations(roll: float, pitch: float) -> None:
    r, p = tilt(_rot(roll, pitch))
    assert r == pytest.approx(roll, abs=1e-12) and p == pytest.approx(pitch, abs=1e-12)


@pytest.mark.parametrize("foot_tilt", [(0.0, 0.0), (0.035, -0.052), (-0.02, 0.03)])
@pytest.mark.parametrize("pelvis_tilt", [(0.0, 0.0), (0.01, 0.02)])
def test_leg_angles_put_the_foot_where_asked(model: RobotModel, foot_tilt, pelvis_tilt) -> None:
    """Forward kinematics of the IK's angles: the ankle (foot frame) within 0.1 mm of its
    target and the foot orientation within 3 mrad (first order in the tilt, by design), for
    a tilted pelvis and a foot on a 3° / 2° slope."""
    params = model.params
    hips = hip_offsets(params)
    R_p = _rot(*pelvis_tilt)
    p_p = np.array([0.1, 0.02, 1.05])
    q = np.zeros(18)
    targets = []
    for i, sl in ((0, slice(0, 6)), (1, slice(6, 12))):
        R_f = _rot(*foot_tilt)
        ankle = p_p + R_p @ hips[i] + np.array([0.05 * (1 - 2 * i), 0.01, -0.80])
        q[sl] = leg_angles(params, hips[i], R_p, p_p, ankle, R_f)
        targets.append((ankle, R_f))
    q_pin = np.concatenate([p_p, pin.Quaternion(R_p).coeffs(), q])
    data = model.model.createData()
    pin.forwardKinematics(model.model, data, q_pin)
    for i, (ankle, R_f) in enumerate(targets):
        oMi = data.oMi[model.foot_joint_ids[i]]
        assert np.linalg.norm(oMi.translation - ankle) < 1e-4
        assert np.linalg.norm(pin.log3(R_f.T @ oMi.rotation)) < 3e-3


def test_centre_of_pressure_of_a_known_load() -> None:
    P = np.array([[0.17, 0.06, 0.0], [0.17, -0.06, 0.0], [-0.08, 0.06, 0.0], [-0.08, -0.06, 0.0]])
    F = np.array([300.0, 100.0, 100.0, 100.0])
    c = centre_of_pressure(F, P)
    assert c == pytest.approx([(0.17 * 400 - 0.08 * 200) / 600, 0.06 * 200 / 600])


def _built(tmp_path, *over: str):
    from bipedrl.config import compose
    from bipedrl.experiment.build import build

    cfg = compose(list(over)).validate()
    return cfg, build(cfg, tmp_path)


def _loop(cfg, b, n: int, each=None) -> None:
    from bipedrl.balance.support import SupportDetector
    from bipedrl.experiment.build import torque_limits

    plant, ctrl, ref_src = b.plant, b.controller, b.reference
    b.reset()
    ctrl.reset_episode()
    sup, lim = SupportDetector(), torque_limits(cfg)
    for k in range(n):
        s = plant.sense()
        s.support = sup.update(s.foot_normal_force())
        kp = k if ctrl.qref is None else ctrl.qref.plan_step(k)  # the gait clock's sample
        tau = ctrl.torques(s, ref_src.at(kp))
        if each is not None:
            each(k, s, ctrl)
        plant.apply(np.clip(tau, -lim, lim))
        plant.step()
    plant.close()


def _standing(tmp_path, *over: str):
    """The flat walk's footholds q_ref (tracking) at t = 0, after one step that latched both
    feet: (cfg, built, stabilizer, the sensed State, the reference at 0)."""
    cfg, b = _built(tmp_path, "experiment=flat_walk", "controller=tracking",
                    "controller.qref=true", *over)
    qr = b.controller.qref
    b.reset()
    s = b.plant.sense()
    qr.model.update(s)
    ref = b.reference.at(0)
    qr.reference(s, ref)  # latches both feet (standing: nominal share 50 / 50)
    assert qr.contact.all()
    return cfg, b, qr, s, ref


def test_dcm_feedback_and_the_ankle_loop_push_the_right_way(tmp_path) -> None:
    """The desired ZMP is 0_zmp + k (ξ − ξ_0) (k > 1: the divergent component decays); a CoP
    behind its desired place turns the ankle toe down (pitch +), one to the left of it rolls
    the ankle + (the +y side up)."""
    cfg, b = _built(tmp_path, "experiment=flat_walk", "controller=tracking",
                    "controller.qref=true")
    qr = b.controller.qref
    # the ankle loop on one synthetic step: the CoP moved off its desired place by an uneven
    # load on the corners
    b.reset()
    s = b.plant.sense()
    b.controller.qref.model.update(s)
    qr.reset_episode()
    P = s.corner_points[0]
    F0 = np.array(b.reference.gait.sole_forces0[0, 0], float)
    want = centre_of_pressure(F0, P)
    # corners: rear right, rear left, front right, front left
    F = F0 * np.array([1.0, 1.3, 0.7, 0.9])
    s.sole_forces = np.array(s.sole_forces, float)
    s.sole_forces[0] = F
    qr.xi_err = np.zeros(2)
    ankle_loop(qr, s, 0, single=False)
    e = want - centre_of_pressure(F, P)
    assert abs(e[0]) > 0.005 and abs(e[1]) > 0.005
    assert np.sign(qr.ankle[0, 0]) == np.sign(e[0])  # CoP behind its target: toe down (+)
    assert np.sign(qr.ankle[0, 1]) == -np.sign(e[1])  # CoP left (+y) of it: roll − (+y up)
    # the DCM feedback through the first steps of the loop
    seen = []

    def each(k, s, ctrl):
        seen.append((qr.p_d - qr.zmp0, qr.xi_err.copy(), qr.contact.copy()))

    _loop(cfg, b, 50, each)
    c = cfg.controller.stabilizer
    for dp, xi, contact in seen:
        k = c.k_dcm_double if contact.all() else c.k_dcm_single
        assert np.allclose(dp, k * xi)


def test_a_held_foot_keeps_its_pose_through_a_step(tmp_path) -> None:
    """Flat walk, tracking on the footholds q_ref: through the first single support the
    support foot's target stays within 1 mm of where it stood (the pad-sink feed-forward moves
    it < 1 mm), the real sole within 5 mm (its pad is horizontally compliant), and the swing foot
    lands within 30 ms of the nominal 4.4 s."""
    cfg, b = _built(tmp_path, "experiment=flat_walk", "controller=tracking",
                    "controller.qref=true")
    qr = b.controller.qref
    target, real, fz = [], [], []

    def each(k, s, ctrl):
        target.append(qr.hold_p[0].copy())
        real.append(s.corner_points[0].mean(axis=0))
        fz.append(s.foot_normal_force())

    _loop(cfg, b, 4500, each)
    target, real, fz = np.array(target), np.array(real), np.array(fz)
    ss = slice(3850, 4350)  # the first single support on the left foot
    assert np.linalg.norm(target[ss] - target[ss.start], axis=1).max() < 1e-3
    assert np.linalg.norm(real[ss] - real[ss.start], axis=1).max() < 5e-3
    td = (3800 + np.flatnonzero(fz[3800:, 1] > 50.0)[0]) * cfg.dt
    assert abs(td - 4.4) < 0.03


def _run(tmp_path, name: str, *over: str) -> dict:
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    cfg = compose(list(over))
    cfg.recording.progress = "off"
    cfg.recording.mcap = False
    return run(cfg.validate(), tmp_path / name, in_process_writer=True)


def test_the_hybrid_controller_walks_ten_steps(tmp_path) -> None:
    """flat_walk under the full hybrid controller (P1 on the footholds q_ref, GARIC, P3): no
    fall, every one of the 10 steps lands within 50 ms of its nominal touch-down, each step
    0.40 m within 5 %, the ZMP inside Z1 ≥ 95 % of the time."""
    s = _run(tmp_path, "walk", "experiment=flat_walk", "controller=hybrid")
    assert s["status"] == "completed" and not s["fell"]
    assert s["safety_zone_fraction"] >= 0.95
    st = pd.read_csv(tmp_path / "walk" / "steps.csv")
    nominal = sorted(st["t_touchdown_nominal_s"].dropna().unique())
    assert len(nominal) == 10  # the 10 steps (the last closes beside the other foot)
    for t0 in nominal:  # the first touch-down nearest each nominal one
        first = st[st["t_touchdown_nominal_s"] == t0].iloc[0]
        assert abs(first["t_touchdown_s"] - t0) < 0.05, first.to_dict()
        if t0 < nominal[-1]:
            assert abs(abs(first["step_length_m"]) - 0.40) < 0.02


def test_a_landing_into_a_2cm_pit_does_not_throw_the_robot(tmp_path) -> None:
    """The half-step with the ground 2 cm lower under its landing foot (unknown to the
    controller): the swing foot keeps descending at the bounded speed, lands late, and the
    robot neither falls nor leaves the ground. (The strike is hard — measured 2.1 kN — and in
    the 10-step walk a 1 cm pit under the first step still ends in a fall: README.) The plan
    ends with the half-step's double support (``halfstep_ds_tail``: a longer run would go on
    with the next step by the clock, and lift the support foot before the late one lands)."""
    s = _run(tmp_path, "pit", "experiment=flat_halfstep", "controller=hybrid",
             "terrain.height_step.step=1", "terrain.height_step.height=-0.02", "duration=1.0",
             "gait.halfstep_ds_tail=0.15")
    assert s["status"] == "completed" and not s["fell"]
    m = pd.read_csv(tmp_path / "pit" / "metrics.csv")
    td = m.t[m.fz_right > 50.0].iloc[0]
    assert td > 0.65  # late: nominal 0.6 s, 2 cm lower than planned
    assert not ((m.fz_left < 1.0) & (m.fz_right < 1.0)).any()
    assert math.isfinite(s["zmp_err_rms_x"])


def test_urdf_ankle_indices() -> None:
    from bipedrl.control.qref.targets import ANKLE_PITCH, ANKLE_ROLL

    assert [URDF_JOINTS[i] for i in ANKLE_PITCH] == ["left_ankle_pitch", "right_ankle_pitch"]
    assert [URDF_JOINTS[i] for i in ANKLE_ROLL] == ["left_ankle_roll", "right_ankle_roll"]


def test_compiled_quaternion_rotation_is_pinocchio_s_bit_for_bit() -> None:
    """The compiled pass's pelvis rotation from the measured quaternion (not normalised) is
    Eigen's ``toRotationMatrix`` of it (the numpy step's), to the bit."""
    from bipedrl.control.qref.targets import quat_matrix, quat_rot

    rng = np.random.default_rng(0)
    for _ in range(2000):
        q = rng.normal(0, 1, 4)
        q *= (1.0 + rng.normal(0, 1e-6)) / np.linalg.norm(q)
        assert np.array_equal(quat_rot(q), quat_matrix(q))


def test_compiled_exp3_is_pinocchio_s_bit_for_bit() -> None:
    """The compiled pass's rotation of the blended start pose is ``pin.exp3`` (the numpy
    step's), to the bit, through its Taylor branch (tiny angles, late in a walk) and beyond."""
    from bipedrl.control.qref.targets import exp3

    rng = np.random.default_rng(0)
    for scale in (1e-9, 1e-6, 1e-5, 1e-4, 3e-4, 1e-3, 1e-2, 0.1, 1.0):
        for _ in range(500):
            v = rng.normal(0, scale, 3)
            assert np.array_equal(exp3(v), pin.exp3(v))
    assert np.array_equal(exp3(np.zeros(3)), pin.exp3(np.zeros(3)))


def test_nominal_loads_per_sample_are_the_sums_of_each_step(tmp_path) -> None:
    """The per-sample nominal load of each foot (``_F0_sum``, taken once) is what summing
    that sample's sensors gives (the plan-loads rules compare consecutive samples)."""
    cfg, b = _built(tmp_path, "experiment=flat_walk", "controller=hybrid")
    b.plant.close()
    qr = b.controller.qref
    F0 = np.asarray(qr.gait.sole_forces0, float)
    assert all(np.array_equal(qr._F0_sum[k], F0[k].sum(axis=1)) for k in range(len(F0)))


def test_compiled_leg_kernel_matches_numpy(model: RobotModel) -> None:
    """The compiled leg IK of the 1 kHz loop against the readable :func:`leg_angles`."""
    from bipedrl.control.qref.targets import leg_kernel

    params = model.params
    L = [params.links[n].length for n in ("thigh", "shin", "ankle")]
    hips = hip_offsets(params)
    rng = np.random.default_rng(0)
    out = np.zeros(6)
    for _ in range(50):
        i = int(rng.integers(2))
        R_p = _rot(*rng.normal(0, 0.03, 2))
        p_p = np.array([0.1, 0.0, 1.05]) + rng.normal(0, 0.02, 3)
        R_f = _rot(*rng.normal(0, 0.05, 2))
        ankle = p_p + R_p @ hips[i] + np.array([*rng.normal(0, 0.1, 2), -0.8])
        assert leg_kernel(hips[i], R_p, p_p, ankle, R_f, *L, out)
        assert np.allclose(out, leg_angles(params, hips[i], R_p, p_p, ankle, R_f), atol=1e-12)
    assert not leg_kernel(hips[0], np.eye(3), np.zeros(3), np.array([0, 0.1, -2.0]),
                           np.eye(3), *L, out)  # out of reach


@pytest.mark.parametrize("single", [False, True])
def test_compiled_cop_loop_matches_numpy(tmp_path, single: bool) -> None:
    cfg, b = _built(tmp_path, "experiment=flat_walk", "controller=tracking",
                    "controller.qref=true")
    qr = b.controller.qref
    b.reset()
    s = b.plant.sense()
    rng = np.random.default_rng(1)
    s.sole_forces = np.array(s.sole_forces, float) * rng.uniform(0.5, 1.5, (2, 4))
    b.plant.close()
    for k in (0, 3900):
        qr.xi_err = rng.normal(0, 0.02, 2)
        qr.contact[:] = [True, not single]
        start = rng.normal(0, 0.01, (2, 2))
        qr.ankle = start.copy()
        ankle_loop(qr, s, k, single)  # the compiled loop
        fast = qr.ankle.copy()
        qr.ankle = start.copy()
        cop_control(qr, s, k, single)
        assert np.allclose(fast, qr.ankle, atol=1e-15)


def test_packed_plan_and_outputs_are_the_plan_s_arrays(tmp_path) -> None:
    """The plan as q_ref's step takes it (one float array, ``pack_plan``) reads back as the
    plan's arrays (``plan_views``), and the step's outputs are consecutive views of one array
    (``out_views``)."""
    from bipedrl.control.qref.kernel import OUT_SIZE, out_views, plan_views

    _, b = _built(tmp_path, "experiment=flat_halfstep", "controller=hybrid")
    qr = b.controller.qref
    b.plant.close()
    back = plan_views(*qr._plan_fields)
    for name, a, c in zip(qr._plan._fields, qr._plan, back, strict=True):
        assert np.asarray(a).shape == c.shape and np.array_equal(a, c), name
    buf = np.arange(OUT_SIZE, dtype=float)
    out = out_views(buf)
    assert np.array_equal(np.concatenate([np.ravel(x) for x in out]), buf)
    assert [np.size(x) for x in out] == [18, 18, 18, 2, 2, 2, 12]


def test_debounced_contact_changes_after_the_debounce_only() -> None:
    """The q_ref generators' contact: a foot lands after ``debounce`` steps above ``on`` and
    lifts after as many below ``off``; a shorter spike or dip changes nothing."""
    from bipedrl.balance.support import DebouncedContact

    d = DebouncedContact(on=50.0, off=20.0, debounce=3)
    d.reset((True, False))
    assert d.update(np.array([10.0, 60.0])) == ([], [])
    assert d.update(np.array([10.0, 60.0])) == ([], [])
    assert d.update(np.array([30.0, 10.0])) == ([], [])  # the right dips: its count restarts
    for _ in range(2):
        assert d.update(np.array([10.0, 60.0])) == ([], [])
    assert d.update(np.array([10.0, 60.0])) == ([1], [0])  # 3 steps each: right lands, left lifts
    assert list(d.contact) == [False, True]
    with pytest.raises(ValueError):
        DebouncedContact(on=20.0, off=50.0, debounce=3)


def test_swing_leg_follows_the_pelvis_where_it_is(tmp_path) -> None:
    """``swing_pelvis_tau``: held at a pelvis 3 mm below its target in mid-swing, the swing
    leg's angles converge to the ones solved from the measured pelvis position (the swing foot
    then lands where it is aimed, not 3 mm lower); with the correction off they stay apart."""
    import dataclasses

    from bipedrl.robot.joints import LEG_SLICES as LEGS

    cfg, b = _built(tmp_path, "experiment=flat_walk", "controller=tracking",
                    "controller.qref=true")
    qr = b.controller.qref
    k_mid = 4100  # mid-swing of the right foot in the first single support
    states = {}

    def each(k, s, ctrl):
        if k == k_mid:
            states["s"] = s

    _loop(cfg, b, k_mid + 1, each)
    s = states["s"]
    s = dataclasses.replace(s, base_pos=np.asarray(s.base_pos, float) + [0.0, 0.0, -0.003])
    ref = b.reference.at(k_mid)
    qr.model.update(s)
    assert qr.contact.tolist() == [True, False]

    def swing_leg(**opts) -> np.ndarray:
        qr.cfg = dataclasses.replace(qr.cfg, **opts)
        for _ in range(400):  # 8 time constants of 0.05 s
            r = qr.reference(s, ref)
        return r.q0[LEGS[1]].copy()  # (q_ref's arrays are written again by the next step)

    measured = swing_leg(swing_pelvis_tau=cfg.dt)  # dt / τ = 1: the error itself
    qr.pelvis_err[:] = 0.0
    filtered = swing_leg(swing_pelvis_tau=0.05)
    target = swing_leg(swing_pelvis_tau=0.0)
    assert np.abs(filtered - measured).max() < 2e-4
    assert np.abs(target - measured).max() > 2e-3  # 3 mm at a 0.8 m leg


@pytest.mark.parametrize("over", [
    # the 2 cm pit: a late foot's descent, the P3 displacement, the swing poles' late landing
    ("experiment=flat_halfstep", "terrain.height_step.step=1",
     "terrain.height_step.height=-0.02", "duration=1.0", "gait.halfstep_ds_tail=0.15"),
    # the slope: the start pose blended in, the ground under each foot, weight transfers
    ("experiment=slope_3deg", "duration=1.0"),
    # the pelvis lowered for the measured ground, along its ramp
    ("experiment=slope_3deg", "duration=1.0", "controller.stabilizer.reach_ratio=0.98"),
    # the half-step with the contact rule that is off in hybrid: the lift-off below
    # liftoff_swing; the own CoP loop beside P2
    ("experiment=flat_halfstep", "duration=1.0", "controller.stabilizer.liftoff_swing=50",
     "controller.stabilizer.cop_with_p2=true"),
    # phases by contact (the gait clock), through the landing of the 2 cm pit
    ("experiment=flat_halfstep", "terrain.height_step.height=-0.02", "duration=1.0",
     "gait.halfstep_ds_tail=0.15", "controller.stabilizer.clock.on=true"),
    # without the legs' yield (on in hybrid: every case above has it)
    ("experiment=flat_halfstep", "duration=1.0", "controller.stabilizer.leg_damper=0"),
])
def test_compiled_footholds_step_is_the_numpy_step_bit_for_bit(tmp_path, over) -> None:
    """The footholds q_ref runs each step, the first included, in one compiled pass
    (``footholds_step``); the numpy step (``tests/reference_kernels.NumpyFootholdQRef``) is its
    readable form. Through a landing both give the same q_ref, q̇_ref, ZMP targets and so the
    same run, to the bit."""
    refs: dict[bool, list[np.ndarray]] = {}
    for compiled in (False, True):
        cfg, b = _built(tmp_path / str(compiled), "controller=hybrid", *over)
        if not compiled:
            b.controller.qref.__class__ = NumpyFootholdQRef
        rows: list[np.ndarray] = []

        def each(k, s, ctrl, rows=rows):
            r, qr = ctrl.ref, ctrl.qref
            rows.append(np.concatenate([r.q0, r.dq0, r.ddq0, r.zmp0, qr.p_d, qr.xi_err,
                                        qr.ankle.ravel(),
                                        qr.offset, s.q, s.base_pos]))

        _loop(cfg, b, int(round(cfg.duration / cfg.dt)), each)
        refs[compiled] = rows
    a, c = np.array(refs[False]), np.array(refs[True])
    assert a.shape == c.shape and len(a) == 1000
    assert np.array_equal(a, c)  # bit for bit, not approximately
    assert np.abs(a[:, :18] - a[0, :18]).max() > 0.05  # the references moved (a step was taken)


def test_swing_leg_acceleration_feedforward_lands_the_downhill_step_on_time(tmp_path) -> None:
    """``swing_qdd``: on the 3° downhill the swing path in the support sole's frame is the flat
    plan's turned by the slope; without its acceleration in q̈_ref, P1 (ω_n = 20 rad/s) leaves
    the swing sole ≈ a / ω_n² below its aim and the first steps land 26–44 ms early (measured);
    with it every touch-down of the first two steps is within 15 ms of the plan."""
    early = {}
    for on in (False, True):
        _run(tmp_path, str(on), "experiment=slope_walk", "controller=hybrid",
             "terrain.slope_x_deg=-3", "terrain.slope_y_deg=0", "duration=4.2",
             f"controller.stabilizer.swing_qdd={str(on).lower()}")
        st = pd.read_csv(tmp_path / str(on) / "steps.csv")
        first = st.groupby("t_touchdown_nominal_s").first().reset_index()
        early[on] = (first.t_touchdown_s - first.t_touchdown_nominal_s).to_numpy()
        assert len(early[on]) >= 2, st
    assert np.min(early[False][:2]) < -0.02  # without it: a step lands > 20 ms early
    assert np.max(np.abs(early[True][:2])) < 0.015


@pytest.mark.parametrize("reland", [0.0, 100.0])
def test_a_foot_unloaded_in_double_support_descends_until_it_lands(tmp_path, reland) -> None:
    """``reland_load``: standing (the plan loads both feet), the left sole's sensors go to zero:
    once the debounced contact drops, the left foot's target descends along the ground normal
    at ``descent_speed`` (its leg lengthens step by step: the knee unbends), and where its load
    comes back it is latched (held) again. Off, the unloaded foot is aimed at the ground
    surface, and its target stays where it is."""
    cfg, b, qr, s, ref = _standing(tmp_path, f"controller.stabilizer.reland_load={reland}")
    c = cfg.controller.stabilizer
    loaded = np.array(s.sole_forces, float)
    s.sole_forces = loaded.copy()
    s.sole_forces[0] = 0.0
    knee, up = [], 0
    for _ in range(c.debounce + 20):
        knee.append(float(np.asarray(qr.reference(s, ref).q0)[3]))  # left knee (URDF 3)
        up += not qr.contact[0]
    assert not qr.contact[0] and up >= 20
    after = np.diff(knee[-(up - 1):])
    if reland > 0.0:
        assert qr._late_on[0]
        assert np.all(after < 0.0)  # the foot goes down every step
        assert qr.descent[0] == pytest.approx(up * c.descent_speed * cfg.dt)  # at 0.1 m/s
    else:
        assert not qr._late_on[0]
        assert np.abs(after).max() < 1e-9
    s.sole_forces = loaded
    for _ in range(c.debounce + 1):
        qr.reference(s, ref)
    assert qr.contact[0] and not qr._late_on[0] and not qr._swung[0]  # landed, latched


@pytest.mark.parametrize("liftoff", [0.0, 50.0])
def test_a_foot_in_its_nominal_swing_lifts_off_below_liftoff_swing(tmp_path, liftoff) -> None:
    """``liftoff_swing``: at the plan's lift-off a trailing foot that still carries 30 N (above
    the 20 N lift-off threshold) is released, debounced, with 50 N; without it stays in contact,
    held at its foothold (the frozen zero rules on the slope walk never swung that foot)."""
    cfg, b, qr, s, _ = _standing(tmp_path, f"controller.stabilizer.liftoff_swing={liftoff}")
    c = cfg.controller.stabilizer
    k = int(np.flatnonzero(qr._swing_nom >= 0)[0])  # the first nominal swing
    i = int(qr._swing_nom[k])
    s.t = k * cfg.dt
    s.sole_forces = np.array(s.sole_forces, float)
    s.sole_forces[i] = 30.0 / 4  # 30 N on the swing foot, between the two thresholds
    s.sole_forces[1 - i] = 2 * np.array(b.reference.gait.sole_forces0[0].sum() / 8)
    for _ in range(c.debounce + 1):
        qr.reference(s, b.reference.at(k))
    assert qr.contact[1 - i]
    assert qr.contact[i] == (liftoff == 0.0)
