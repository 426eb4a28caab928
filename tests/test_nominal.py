"""``experiment=nominal`` (issue 4): the nominal half-step recorded like a run, no physics.

Invariants: the summary's step geometry, the model ZMP of the nominal motion inside Z1 and
close to the planned ZMP, the nominal torques balance the dynamics with the nominal foot
wrenches, and ``/tf`` carries every link under the names PyBullet gives them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bipedrl.config import Config
from bipedrl.experiment.nominal import nominal_torques, run_nominal
from bipedrl.gait.config import GaitConfig
from bipedrl.recording.gaitfile import load_gait
from bipedrl.recording.reader import read_topic, topics
from bipedrl.robot.params import RobotParams
from bipedrl.robot.urdf import urdf_link_names


def nominal_config() -> Config:
    cfg = Config(name="nominal", plant="none", duration=0.0,
                 gait=GaitConfig(kind="halfstep", step_length=0.40, step_period=0.75))
    cfg.recording.progress = "off"
    return cfg.validate()


@pytest.fixture(scope="module")
def nominal_run(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("nominal")
    return out, run_nominal(nominal_config(), out)


def test_writes_the_run_files(nominal_run):
    out, _ = nominal_run
    for name in ("metrics.csv", "summary.csv", "log.mcap", "nominal.npz"):
        assert (out / name).is_file(), name


def test_summary_step_and_balance(nominal_run):
    out, s = nominal_run
    assert s["status"] == "completed"
    assert abs(s["step_length_m"] - 0.400) <= 0.001
    assert s["step_period_s"] == pytest.approx(0.75, abs=1e-9)
    assert s["safety_zone_fraction"] == 1.0
    assert s["zmp_err_rms_x"] < 0.010 and s["zmp_err_rms_y"] < 0.010
    assert pd.read_csv(out / "summary.csv").iloc[0]["step_length_m"] == pytest.approx(0.4, abs=1e-3)


def test_zmp_error_is_model_minus_planned(nominal_run):
    """The writer's ZMP (from F_i⁰ and the corners) is the model ZMP of the nominal motion,
    and zmp0 is the planned ZMP, so zmp_err = model − planned."""
    out, _ = nominal_run
    m = pd.read_csv(out / "metrics.csv")
    g = load_gait(out / "nominal.npz")
    assert len(m) == len(g.t)
    np.testing.assert_allclose(m[["zmp_x", "zmp_y"]].to_numpy(), g.zmp_model, atol=1e-6)
    np.testing.assert_allclose(m[["zmp0_x", "zmp0_y"]].to_numpy(), g.zmp_planned, atol=1e-6)
    assert set(m["phase"]) == {"ssp", "dsp"}
    assert (m.filter(regex=r"^dq_\d+$").to_numpy() == 0).all()


def test_nominal_torques_balance_the_base(nominal_run):
    """With the nominal foot wrenches as external forces, the inverse dynamics leaves no
    residual on the floating base (the wrenches add up to the motion's ground wrench)."""
    from bipedrl.model.kinematics import BodyModel

    out, _ = nominal_run
    g = load_gait(out / "nominal.npz")
    tau, res = nominal_torques(BodyModel(RobotParams()), g)
    assert np.abs(res).max() < 1e-6 * 78.66 * 9.81
    assert np.isfinite(tau).all() and np.abs(tau).max() > 10.0  # the legs carry the weight
    m = pd.read_csv(out / "metrics.csv")
    assert np.isfinite(m.filter(regex=r"^tau_\d+$").to_numpy()).all()


def test_tf_has_every_pybullet_link(nominal_run):
    import pybullet as pb

    from bipedrl.robot.urdf import write_urdf

    out, _ = nominal_run
    assert topics(out / "log.mcap")["/tf"] == "foxglove.FrameTransforms"
    cid = pb.connect(pb.DIRECT)
    try:
        rid = pb.loadURDF(str(write_urdf(RobotParams(), out / "oracle.urdf")),
                          physicsClientId=cid)
        names = {"pelvis"} | {pb.getJointInfo(rid, i, physicsClientId=cid)[12].decode()
                              for i in range(pb.getNumJoints(rid, physicsClientId=cid))}
    finally:
        pb.disconnect(cid)
    assert set(urdf_link_names(RobotParams())) == names
    tf = read_topic(out / "log.mcap", "/tf")
    assert len(tf) >= 70  # every 10 ms over 0.75 s
    first = tf["transforms"].iloc[0]
    assert {tr["child_frame_id"] for tr in first} == names
    assert all(tr["parent_frame_id"] == "world" for tr in first)
    # the support (left) foot's frame stands still on the ground, ankle_height above the sole
    left = [next(tr for tr in msg if tr["child_frame_id"] == "left_foot")["translation"]
            for msg in tf["transforms"]]
    z = np.array([p["z"] for p in left[: len(left) * 3 // 4]])
    np.testing.assert_allclose(z, RobotParams().geometry.ankle_height, atol=1e-6)
