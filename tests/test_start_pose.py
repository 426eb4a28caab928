"""The walk's start pose on an inclined ground (``terrain.start``): perpendicular (the flat
start rotated with the ground) or upright (the soles on the plane, the pelvis upright where
q_ref's footholds put it at t = 0)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from bipedrl.robot.frames import quat_to_matrix


def _built(tmp_path, *over: str):
    from test_qref import _built as built

    return built(tmp_path, "experiment=slope_walk", "controller=hybrid", *over)


def _placed(b) -> tuple[np.ndarray, np.ndarray, list]:
    """Base rotation (world), the 8 sole corners (world) and the soles' rotations (world) of
    the start placed without the pads' sink and tilt."""
    b.plant.reset(b.init, pivot=b.pivot)
    s = b.plant.sense()
    feet = b.plant._feet
    R_feet = [quat_to_matrix(np.array(f[5])) for f in feet]
    return quat_to_matrix(s.base_quat), s.corner_points.reshape(-1, 3), R_feet


@pytest.mark.parametrize("slope", [(3.0, 2.0), (-5.0, 3.0), (5.0, -3.0)])
def test_upright_start_stands_upright_with_its_soles_on_the_plane(tmp_path, slope) -> None:
    g1, g2 = slope
    over = (f"terrain.slope_x_deg={g1}", f"terrain.slope_y_deg={g2}")
    cfg_u, up = _built(tmp_path / "u", "terrain.start=upright", *over)
    _, perp = _built(tmp_path / "p", "terrain.start=perpendicular", *over)
    R_gw = up.plant.R_gw
    n = R_gw[:, 2]
    Rb_u, corners_u, feet_u = _placed(up)
    Rb_p, corners_p, feet_p = _placed(perp)
    # the perpendicular start is tilted with the ground, the upright one is not
    tilt = np.degrees(np.arccos(n[2]))
    assert np.degrees(np.linalg.norm(pin.log3(Rb_p))) == pytest.approx(tilt, abs=0.05)
    assert np.degrees(np.linalg.norm(pin.log3(Rb_u))) < 1e-6
    # both put every sole corner on the plane through the origin and the soles parallel to it
    for corners, feet in ((corners_u, feet_u), (corners_p, feet_p)):
        assert np.abs(corners @ n).max() < 1e-5  # m (the flat plan itself: ≈ 1 µm)
        for Rf in feet:
            assert np.degrees(np.linalg.norm(pin.log3(R_gw.T @ Rf))) < 1e-5
    # at the same places on the ground
    assert np.abs(corners_u - corners_p).max() < 1e-6
    # the upright pelvis stands above the planned place: its ground projection along the
    # vertical is the planned pelvis moved with the soles (not the slope-normal projection)
    gait = up.reference.gait
    sensors = up.plant.params.sole_sensor_positions().mean(axis=0)  # sole origin -> centre
    sup = np.asarray(gait.foot_pos[0], float).mean(axis=0) + sensors
    above = up.plant.sense().base_pos - corners_u.mean(axis=0)
    planned = gait.base_pos[0] - sup
    assert np.abs(above[:2] - planned[:2]).max() < 2e-3
    assert cfg_u.terrain.start == "upright"


def test_upright_start_on_flat_ground_is_the_nominal(tmp_path) -> None:
    _, up = _built(tmp_path / "u", "terrain.start=upright", "terrain.slope_x_deg=0",
                   "terrain.slope_y_deg=0")
    _, perp = _built(tmp_path / "p", "terrain.start=perpendicular", "terrain.slope_x_deg=0",
                     "terrain.slope_y_deg=0")
    assert np.abs(up.init.q - perp.init.q).max() < 1e-8
    assert np.abs(up.init.base_pos - perp.init.base_pos).max() < 1e-9
    assert np.abs(up.init.base_quat - perp.init.base_quat).max() < 1e-12
    assert up.sink == pytest.approx(perp.sink, abs=1e-9)


def test_q_ref_starts_on_its_own_reference_when_upright(tmp_path) -> None:
    """q_ref's start offset (the start pose − its pelvis target, blended out with
    ``tau_start``) is the pads' sink and tilt alone when upright; perpendicular it holds the
    slope's tilt of the pelvis."""
    from test_qref import _loop

    offsets = {}
    for start in ("upright", "perpendicular"):
        cfg, b = _built(tmp_path / start, f"terrain.start={start}")
        _loop(cfg, b, 1)
        offset = b.controller.qref._start  # (6,): position, then rotation (log)
        dp, dR = offset[:3], offset[3:]
        offsets[start] = (np.linalg.norm(dp), np.linalg.norm(dR))
    tilt = np.radians(np.hypot(3.0, 2.0))
    assert offsets["perpendicular"][1] == pytest.approx(tilt, rel=0.05)
    assert offsets["upright"][1] < 0.1 * tilt
    assert offsets["upright"][0] < 0.1 * offsets["perpendicular"][0]


def test_the_slope_walks_start_upright_and_the_papers_half_steps_perpendicular() -> None:
    from bipedrl.config import compose

    for name, start in (("slope_walk", "upright"), ("robust_slopes", "upright"),
                        ("slope_learn", "upright"), ("slope_walk_learn", "upright"),
                        ("train_residual", "upright"), ("slope_3deg", "perpendicular"),
                        ("slope_ssp_learn", "perpendicular"), ("flat_walk", "perpendicular")):
        assert compose([f"experiment={name}"]).terrain.start == start, name
