"""Invariants of the nominal gait (issue 4): step geometry, ZMP balance of the multibody
model, exact foot placement, joint limits, derivative consistency, reaction balance."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from reference_kernels import sole_corners

from bipedrl.balance.polygon import convex_hull, signed_distance
from bipedrl.gait import GaitConfig, link_positions, plan
from bipedrl.gait.preview import preview_gains, preview_track
from bipedrl.gait.reactions import spring_distribution
from bipedrl.model.kinematics import BodyModel
from bipedrl.robot.joints import LIMITS, URDF_JOINTS, joint_kind, to_paper
from bipedrl.robot.params import RobotParams

Z1_MARGIN = 0.025  # m, safety zone Z1 inside the support polygon
PARAMS = RobotParams()


@pytest.fixture(scope="module")
def halfstep():
    return plan(PARAMS, GaitConfig(kind="halfstep"))


@pytest.fixture(scope="module")
def walk():
    return plan(PARAMS, GaitConfig(kind="walk", n_steps=10))


@pytest.fixture(params=["halfstep", "walk"])
def gait(request, halfstep, walk):
    return halfstep if request.param == "halfstep" else walk


def test_step_length_and_period(gait):
    assert abs(gait.step_length_m - 0.40) <= 0.001
    assert gait.step_period_s == pytest.approx(0.75, abs=1e-9)


def test_halfstep_window(halfstep):
    g = halfstep
    assert g.t[0] == 0.0 and len(g.t) == 750  # [0, T) at 1 kHz
    assert g.support[0] == "left" and g.swing[0] == "right"
    assert np.all(g.support[:600] == "left") and np.all(g.support[600:] == "double")
    np.testing.assert_allclose(g.heel_strike_times, [0.6], atol=1e-9)
    hs = 600  # heel strike sample: the feet are l apart, both on the ground
    assert g.foot_pos[hs, 1, 0] - g.foot_pos[hs, 0, 0] == pytest.approx(0.40, abs=1e-9)
    assert np.all(np.abs(g.foot_pos[hs:, :, 2]) < 1e-12)
    # steady walk: the robot moves at the walk's mean speed l / T from the first sample
    assert np.mean(g.base_lin_vel[:, 0]) == pytest.approx(0.40 / 0.75, rel=0.03)
    assert g.base_lin_vel[0, 0] > 0.3


def test_halfstep_window_follows_a_longer_run(halfstep):
    """A run longer than T keeps the walk the half-step is cut from going: the first T of the
    longer window is the half-step itself, what follows is the next single support (the right
    foot now carries, the left swings), and a window past the walk's end is refused."""
    from bipedrl.gait.config import gait_for_run

    cfg = GaitConfig(kind="halfstep")
    assert gait_for_run(cfg, 0.001, 0.0) == cfg  # 0: the gait's length
    assert gait_for_run(cfg, 0.001, 0.5) == cfg  # shorter runs stop early, same plan
    g = plan(PARAMS, gait_for_run(cfg, 0.001, 1.0))
    assert len(g.t) == 1000
    for key in ("q0", "base_pos", "foot_pos", "zmp_model", "com", "sole_forces0"):
        np.testing.assert_allclose(getattr(g, key)[:750], getattr(halfstep, key)[:750],
                                   atol=1e-9, err_msg=key)
    assert np.all(g.support[750:] == "right") and np.all(g.swing[750:] == "left")
    assert g.foot_pos[-1, 0, 2] > 0.01  # the left foot is in the air at 1.0 s
    with pytest.raises(ValueError, match="past the walk"):
        plan(PARAMS, gait_for_run(cfg, 0.001, 30.0))


def test_zmp_inside_z1_and_close_to_plan(gait):
    sensors = PARAMS.sole_sensor_positions()
    margins = np.empty(len(gait.t))
    for k in range(len(gait.t)):
        feet = {"left": [0], "right": [1], "double": [0, 1]}[gait.support[k]]
        corners = sole_corners(gait.foot_pos[k, feet], sensors).reshape(-1, 2)
        margins[k] = signed_distance(gait.zmp_model[k], convex_hull(corners))
    assert margins.min() >= Z1_MARGIN, f"min ZMP margin {margins.min():.4f} m"
    err = gait.zmp_model - gait.zmp_planned
    rms = np.sqrt(np.mean(err**2, axis=0))
    assert np.all(rms <= 0.010), f"RMS ZMP error {rms} m"
    assert np.all(np.abs(err).max(axis=0) <= 0.010)  # measured ≈ 2 mm


def test_refinement_reduces_zmp_error(halfstep):
    rms = halfstep.zmp_rms_iterations  # over the whole underlying walk
    assert np.all(rms[-1] < 0.1 * rms[0])


def test_feet_reach_planned_poses(gait):
    body = BodyModel(PARAMS)
    qf = body.q_full(gait.base_pos, gait.q0)
    sole = np.array([0.0, 0.0, -PARAMS.geometry.ankle_height])
    fids = [body.model.getFrameId(f"{s}_foot") for s in ("left", "right")]
    for k in range(0, len(gait.t), 7):
        pin.framesForwardKinematics(body.model, body.data, qf[k])
        for f, fid in enumerate(fids):
            oMf = body.data.oMf[fid]
            assert np.linalg.norm(oMf.act(sole) - gait.foot_pos[k, f]) < 1e-4
            R_plan = pin.Quaternion(gait.foot_quat[k, f, 3], *gait.foot_quat[k, f, :3])
            rot_err = pin.log3(R_plan.toRotationMatrix().T @ oMf.rotation)
            assert np.linalg.norm(rot_err) < 1e-4


def test_swing_foot_above_ground_and_support_foot_on_it(gait):
    assert gait.foot_pos[:, :, 2].min() >= -1e-12
    for f, side in enumerate(("left", "right")):
        on = (gait.support == side) | (gait.support == "double")
        assert np.all(np.abs(gait.foot_pos[on, f, 2]) < 1e-12)
    swinging = (gait.support != "double")
    assert gait.foot_pos[swinging, :, 2].max() == pytest.approx(0.05, abs=1e-4)


def test_joint_limits_and_bent_knees(gait):
    for i, name in enumerate(URDF_JOINTS):
        lim = LIMITS[joint_kind(name)]
        assert lim.lower <= gait.q0[:, i].min() and gait.q0[:, i].max() <= lim.upper, name
    knees = [URDF_JOINTS.index("left_knee"), URDF_JOINTS.index("right_knee")]
    assert gait.q0[:, knees].min() > 0.3  # away from the straight-knee singularity


def test_derivatives_consistent(gait):
    dt = gait.dt
    fd_dq = (gait.q0[2:] - gait.q0[:-2]) / (2 * dt)
    fd_ddq = (gait.dq0[2:] - gait.dq0[:-2]) / (2 * dt)
    # central differences at 1 ms: error ≈ dt²/6 · d³q/dt³ (measured ≤ 3e-4 rad/s and
    # ≤ 0.01 rad/s²), except next to a touch-down, where the swing-foot jerk jumps:
    # there the error is ≈ dt·|Δ d³q/dt³| / 4 (measured 0.28 rad/s²)
    assert np.abs(fd_dq - gait.dq0[1:-1]).max() < 2e-3  # rad/s
    err = np.abs(fd_ddq - gait.ddq0[1:-1]).max(axis=1)  # (N - 2,)
    change = np.flatnonzero(gait.support[1:] != gait.support[:-1])  # phase boundaries
    near = np.zeros(len(gait.t), bool)
    for c in change:
        near[max(c - 1, 0):c + 3] = True
    assert err[~near[1:-1]].max() < 0.02  # rad/s²
    assert err.max() < 0.5  # rad/s²
    fd_v = (gait.base_pos[2:] - gait.base_pos[:-2]) / (2 * dt)
    fd_a = (gait.base_lin_vel[2:] - gait.base_lin_vel[:-2]) / (2 * dt)
    assert np.abs(fd_v - gait.base_lin_vel[1:-1]).max() < 1e-5
    assert np.abs(fd_a - gait.base_lin_acc[1:-1]).max() < 1e-2


def test_reactions_balance(gait):
    m = PARAMS.total_mass()
    com_acc = np.gradient(np.gradient(gait.com, gait.dt, axis=0), gait.dt, axis=0)
    F = gait.wrench[:, :, :3].sum(axis=1)  # total ground force = m (a_com + g)
    expected = m * (com_acc + np.array([0.0, 0.0, 9.81]))
    assert np.abs(F - expected)[2:-2].max() < 2.0  # N (FD of the COM; measured 0.6)
    # sensors: non-negative, sum to the normal force, reproduce the tipping moments
    assert gait.sole_forces0.min() >= 0.0
    np.testing.assert_allclose(gait.sole_forces0.sum(axis=2), gait.wrench[:, :, 2], atol=1e-9)
    s = PARAMS.sole_sensor_positions()
    np.testing.assert_allclose(gait.sole_forces0 @ s[:, 1], gait.wrench[:, :, 3], atol=1e-9)
    np.testing.assert_allclose(-gait.sole_forces0 @ s[:, 0], gait.wrench[:, :, 4], atol=1e-9)
    assert np.abs(gait.M0).max() < 1e-6  # moments about the nominal ZMP vanish
    # swing foot carries nothing; landing wrench is zero before touch-down
    for f, side in enumerate(("left", "right")):
        off = (gait.support != "double") & (gait.support != side)
        assert np.all(gait.wrench[off, f] == 0.0)
    assert np.all(gait.F0_landing[gait.support != "double"] == 0.0)


def test_halfstep_landing_force_grows_from_zero(halfstep):
    fz = halfstep.F0_landing[600:, 2]
    assert fz[0] == pytest.approx(0.0, abs=1e-6)  # smooth weight acceptance
    assert np.all(np.diff(fz) >= -1e-6) and fz[-1] > 0.9 * PARAMS.total_mass() * 9.81


def test_spring_distribution_is_rigid_plane():
    D = spring_distribution(PARAMS.sole_sensor_positions())
    F = D @ np.array([700.0, 5.0, -12.0])
    s = PARAMS.sole_sensor_positions()
    # forces of springs under a rigid plane: affine in (x, y) -> F1 + F4 = F2 + F3
    assert F[0] + F[3] == pytest.approx(F[1] + F[2])
    assert F.sum() == pytest.approx(700.0) and F @ s[:, 1] == pytest.approx(5.0)


def test_preview_horizon_matters():
    """Cart-table alone, 0.40 m ZMP steps every 0.75 s with a smooth transfer: the error
    grows tenfold when the horizon drops below two steps."""
    dt, zc = 0.005, 1.07
    t = np.arange(0, 8.0, dt)
    tau = np.clip(t - 1.6, 0.0, 5 * 0.75 - 1e-9)  # 5 steps starting at 1.6 s, then hold
    n = np.floor(tau / 0.75)
    s = np.clip((tau - n * 0.75) / 0.15, 0, 1)
    p = 0.4 * (n + s**3 * (10 - 15 * s + 6 * s * s))
    errs = []
    for horizon in (1.6, 0.8):
        traj = preview_track(preview_gains(dt, zc, horizon, 1.0, 1e-6), p)
        z = traj.x[:, 0] - zc / 9.81 * traj.a[:, 0]
        errs.append(np.sqrt(np.mean((z - p) ** 2)))
    assert errs[0] < 0.005 and errs[1] > 5 * errs[0]  # measured 2.2 mm vs 25 mm


def test_figures(halfstep, tmp_path):
    from bipedrl.report.gait_figures import fig06_stick, fig07_nominal

    links = link_positions(PARAMS, halfstep)
    assert np.allclose(links["pelvis"], halfstep.base_pos)
    p6 = fig06_stick(links, halfstep.t, tmp_path / "fig06_stick.png", tmp_path / "fig06.gif")
    p7 = fig07_nominal(halfstep.t, to_paper(halfstep.q0, "left"),
                       to_paper(halfstep.dq0, "left"), tmp_path / "fig07_nominal.png")
    assert p6.stat().st_size > 10_000 and p7.stat().st_size > 10_000


def test_stick_figure_draws_the_inclined_ground_under_each_snapshot(halfstep, tmp_path,
                                                                    monkeypatch):
    """On a slope the side view's ground segments lie on the plane n·p = 0 (z = x·tan γ1 at
    y = 0 for a longitudinal slope), one under each snapshot; on flat ground it is z = 0."""
    import matplotlib.pyplot as plt

    from bipedrl.report import gait_figures
    from bipedrl.robot.frames import ground_rotation

    links = link_positions(PARAMS, halfstep)
    figs = []
    monkeypatch.setattr(gait_figures, "save_figure", lambda fig, path: figs.append(fig) or path)
    n = ground_rotation(3.0, 0.0)[:, 2]
    gait_figures.fig06_stick(links, halfstep.t, tmp_path / "s.png", n_frames=5, spread=0.5,
                             normal=n)
    ax_s = figs[0].axes[0]
    grey = [ln for ln in ax_s.get_lines() if ln.get_color() == "0.5"]
    assert len(grey) == 5
    for i, ln in enumerate(grey):
        x, z = ln.get_xdata() - i * 0.5, ln.get_ydata()
        y = links["pelvis"][np.linspace(0, len(halfstep.t) - 1, 5).round().astype(int)[i], 1]
        assert np.allclose(n[0] * x + n[1] * y + n[2] * z, 0.0, atol=1e-12)
    assert np.tan(np.radians(3.0)) == pytest.approx((z[1] - z[0]) / (x[1] - x[0]), rel=1e-9)
    plt.close("all")
