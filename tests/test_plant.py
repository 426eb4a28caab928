"""Invariants of the plant (issue 3, "What it must show"): the whole robot in PyBullet on the
elastic footpad (and on rigid contact), under the stand-in controller, through the plant's
public interface. Helpers and the printed numbers: tests/measure_plant.py.

Measured on this machine (python tests/measure_plant.py), for the record:
standing 2 s: mean fz = m·g (+5e-9); ZMP − COM max 0.001 mm with the pad preload of build()
(sink + tilt, work in progress in the checkout); without it (uniform sink) the robot rocked
(≈ 1 Hz, lightly damped): mean vector 0.25 mm, max 7.0 mm. Deflection 0.74 mm. Slopes:
forces within 0.3 %, creep ≤ 0.21 mm. Locked robot, 2 cm drop: peak 10.8 m·g. Topple: fell
at 1.30 s (push at 0.5 s). Rigid vs footpad static ZMP: 2.41 mm (the pad lean).
"""

from __future__ import annotations

import math

import measure_plant as M
import numpy as np
import pandas as pd
import pytest

from bipedrl.balance.support import SupportDetector

pytest.importorskip("pybullet")
G = M.G
LAST_S = slice(1000, None)  # the last second of a 2 s stand at dt = 1 ms


@pytest.fixture(scope="module")
def stand() -> dict:
    b = M.built("experiment=stand")
    r = M.simulate(b, 2000)
    r["mg"] = b.plant.mass * G
    r["static_deflection"] = b.plant.pad.static_deflection(b.plant.mass * G, 8)
    r["thickness"] = b.plant.pad.params.thickness
    b.plant.close()
    return r


# ----------------------------------------------------------------------- a. standing
def test_standing_force_sum_is_weight(stand) -> None:
    fz, mg = stand["fz"], stand["mg"]
    assert mg == pytest.approx(78.66 * G, rel=1e-9)
    assert fz[LAST_S].mean() == pytest.approx(mg, rel=5e-3)


def test_standing_zmp_is_com_projection_on_average(stand) -> None:
    """The mean over the last second of ZMP − COM_xy is within 2 mm. The bound is on the mean
    because a robot started off equilibrium rocks on the pads (measured with a uniform sink:
    max 7.0 mm, a ≈ 1 Hz pitch mode, ZMP − COM = −(h/g)·ẍ; with build()'s preload: 0.001 mm);
    the max is bounded loosely to catch a robot that starts to tip."""
    d = stand["zmp"][LAST_S] - stand["com"][LAST_S, :2]  # (n, 2)
    assert np.isfinite(d).all()
    assert np.linalg.norm(d.mean(axis=0)) < 2e-3
    assert np.linalg.norm(d, axis=1).max() < 15e-3


def test_standing_pad_deflection(stand) -> None:
    """The pads settle at the static deflection of 8 corners sharing m·g (0.74 mm)."""
    defl = stand["defl"][LAST_S]
    assert 0.0 < defl.max() < 0.5 * stand["thickness"]
    assert defl.mean() == pytest.approx(stand["static_deflection"], rel=0.05)


# ----------------------------------------------------------------------- b. slopes
@pytest.mark.parametrize("slope", M.SLOPES, ids=lambda s: f"{s[0]:+.0f}_{s[1]:+.0f}")
def test_slope_forces_and_creep(slope: tuple[float, float]) -> None:
    """Upright robot, soles flat on the plane (:func:`measure_plant.slope_start`): the ground
    frame sums of the corner forces (State.corner_forces) are m·g·cos and m·g·sin within 1 %,
    the tangential one pointing uphill against gravity; no corner creeps 1 mm in 2 s."""
    s = M.slope_check(*slope)
    assert not s["fell"]
    assert abs(s["normal"]) < 1e-2
    assert abs(s["tangent"]) < 1e-2
    mg = 78.66 * G
    sin = math.hypot(math.sin(math.radians(slope[0])), math.sin(math.radians(slope[1])))
    assert s["tangent_dir_N"] < 1e-2 * mg * sin  # the direction too, not only the size
    assert s["creep"] < 1e-3


def test_reset_puts_soles_on_the_inclined_plane() -> None:
    b = M.built("experiment=stand", "terrain.slope_x_deg=3", "terrain.slope_y_deg=2")
    p = b.plant
    p.reset(b.init, pivot=b.pivot, sink=0.0)  # type: ignore[attr-defined]
    s = p.sense()
    height = s.corner_points @ p.R_gw[:, 2]  # (2, 4) height of every corner above the plane
    p.close()
    assert np.abs(height).max() < 1e-6


# ----------------------------------------------------------------------- c. drops
def test_passive_locked_robot_drop_never_gains_energy() -> None:
    """Joints held by PyBullet's own position motors, sole 2 cm above the ground: after
    touch-down the mechanical energy (kinetic + m·g·z + pad energy) never rises above its
    running minimum by more than 0.2 J (1.3 % of the 15.4 J of the drop; measured 0.13 J for
    one step, at a corner leaving contact), and the drop energy is dissipated."""
    b = M.built("experiment=stand")
    r = M.passive_drop(b, 800)
    b.plant.close()
    E, fz = r["E"], r["fz"]
    k = M._touchdown(fz)
    assert 0 < k < 200
    assert np.abs(np.diff(E[:k])).max() < 0.05  # free fall conserves energy
    after = E[k:]
    gain = after - np.minimum.accumulate(after)
    assert gain.max() < 0.2
    mg = 78.66 * G
    assert after[-1] < after[0] - 0.8 * mg * 0.02  # the 2 cm of potential energy is gone
    assert fz.max() < 20 * mg  # the pad never bottoms through (measured 10.8 m·g)


def test_controlled_drop_settles() -> None:
    """The robot under the stand-in controller dropped from 2 cm: the COM height and the ZMP
    swing less in the last 0.5 s than in the first 0.5 s after touch-down (measured COM z
    14 mm → 0.09 mm, ZMP x 254 mm → 40 mm peak to peak); peak force ≈ 10.4 m·g."""
    d = M.drop_with_controller(1500)
    assert d["n_after"] > 1000
    assert d["com_last"] < 0.2 * d["com_first"]
    assert d["zmp_last"] < d["zmp_first"]
    assert d["com_last"] < 1e-3
    assert d["peak"] < 20 * 78.66 * G


# ----------------------------------------------------------------------- d. topple
def test_topple_falls_with_complete_logs(tmp_path) -> None:
    from bipedrl.experiment.run import run
    from bipedrl.recording.reader import read_topic

    cfg = M.compose("experiment=topple", "recording.progress=off")
    push = cfg.disturbance.pushes[0]
    s = run(cfg, tmp_path, in_process_writer=True)
    assert s["status"] == "fell" and bool(s["fell"])
    t_fall = float(s["fall_time_s"])
    assert push.start < t_fall < cfg.duration  # measured 1.30 s after a push at 0.5 s
    metrics = pd.read_csv(tmp_path / "metrics.csv")
    t = metrics["t"].to_numpy()
    assert t[0] == 0.0 and t[-1] == pytest.approx(t_fall, abs=1.5 * cfg.dt)
    assert np.allclose(np.diff(t), cfg.dt)  # no gap
    zmp = read_topic(tmp_path / "log.mcap", "/zmp")
    com = read_topic(tmp_path / "log.mcap", "/com")
    for df in (zmp, com):
        assert len(df) == len(metrics)
        assert df["t"].iloc[-1] == pytest.approx(t_fall, abs=1.5 * cfg.dt)


# ----------------------------------------------------------------------- e. rigid vs pad
@pytest.fixture(scope="module")
def rigid_footpad() -> dict:
    return M.rigid_vs_footpad(1500)


# The stand posture puts the COM above the centre of the soles (experiment._centred): with
# the COM over the ankles instead (44 mm behind), the heel pads carried more, the robot leaned
# back ≈ 2 mrad and the two static ZMPs differed by 2.41 mm (measured).
def test_static_zmp_rigid_equals_footpad(rigid_footpad) -> None:
    assert rigid_footpad["diff"] < 2e-3


def test_static_zmp_is_the_com_projection(rigid_footpad) -> None:
    """On either contact the static ZMP is the ground projection of that robot's COM."""
    r = rigid_footpad
    # PyBullet's rigid contact (an iterative solver on 4 spheres per sole) is good to 0.2 mm
    for c, tol in (("rigid", 5e-4), ("footpad", 1e-6)):
        assert np.linalg.norm(r[c] - r[f"com_{c}"][:2]) < tol, c
    assert abs(r["rigid"][1] - r["footpad"][1]) < 2e-4


# ----------------------------------------------------------------------- f. support
def test_support_detector_hysteresis() -> None:
    det = SupportDetector(on=50.0, off=20.0)
    det.reset((True, True))
    seq = [  # (fz_left, fz_right) N -> expected support
        ((400, 400), "double"),
        ((780, 30), "double"),   # right at 30 N: above `off`, stays in contact
        ((780, 19), "left"),     # below `off`: lifts off
        ((780, 45), "left"),     # rebound below `on`: no flicker back
        ((780, 49.9), "left"),
        ((700, 60), "double"),   # above `on`: touches down
        ((760, 25), "double"),
        ((10, 760), "right"),
        ((40, 760), "right"),
        ((0, 0), "none"),
        ((55, 0), "left"),
    ]
    for fz, want in seq:
        assert det.update(np.array(fz, float)) == want, fz
    with pytest.raises(ValueError):
        SupportDetector(on=20.0, off=20.0)
