"""The MuJoCo plant (issue 29) against the model and the physics it must share with PyBullet.

Agreement: masses, inertias and the mass matrix of MuJoCo's model against Pinocchio's at
random configurations (MuJoCo's free-joint velocity is [v_world; ω_pelvis], Pinocchio's
[v_pelvis; ω_pelvis]); standing on the pads, flat and on slopes (Σ F = m·g, the ZMP under the
COM); the locked robot dropped 2 cm never gains energy; a forced fall is detected; a PyBullet
run never imports MuJoCo and a MuJoCo run never imports PyBullet. Skipped without mujoco.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile

import measure_plant as M
import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from bipedrl.balance.zmp import zmp_world  # noqa: E402
from bipedrl.robot.frames import quat_to_matrix  # noqa: E402
from bipedrl.robot.joints import URDF_JOINTS  # noqa: E402
from bipedrl.robot.params import RobotParams  # noqa: E402
from bipedrl.sim.footpad import pad_energy  # noqa: E402

G = M.G
LAST_S = slice(1000, None)


def _plant(*overrides: str):
    return M.built("sim=mujoco", *overrides)


@pytest.fixture(scope="module")
def stand() -> dict:
    b = _plant("experiment=stand")
    r = M.simulate(b, 2000)
    r["mass"] = b.plant.mass
    return r


def test_masses_and_inertias_are_the_urdfs() -> None:
    """Every body of MuJoCo's model carries the mass and principal moments of its Table 1 row
    (MuJoCo diagonalises the tensor: the same moments, possibly permuted; the massless
    intermediate links get MuJoCo's minimum, 1e-9 kg)."""
    b = _plant("experiment=stand")
    m = b.plant.m
    L = RobotParams().links
    table = {"pelvis": "lower_trunk", "upper_trunk": "upper_trunk", "head": "head"}
    for s in ("left", "right"):
        for k in ("thigh", "shin", "ankle", "foot", "upper_arm", "forearm"):
            table[f"{s}_{k}"] = k
    for body, row in table.items():
        i = m.body(body).id
        assert m.body_mass[i] == pytest.approx(L[row].mass, rel=1e-12), body
        assert np.sort(m.body_inertia[i]) == pytest.approx(np.sort(L[row].inertia), rel=1e-12)
    assert b.plant.mass == pytest.approx(78.66, abs=1e-8)
    assert b.plant.link_names[0] == "pelvis" and "head" in b.plant.link_names


def _pinocchio_M(model, x: np.ndarray) -> np.ndarray:
    """Pinocchio's M (24, 24) at the configuration x = [p (3), quat xyzw (4), q (18)]."""
    import pinocchio as pin

    return pin.crba(model.model, model.data, x)


@pytest.mark.parametrize("seed", range(5))
def test_mass_matrix_matches_pinocchio(seed: int) -> None:
    """M_mj = Tᵀ M_pin T with v_pin = T v_mj, T = diag(Rᵀ, I₃, I₁₈) (the base's linear
    velocity world → pelvis frame), and the gravity torques g_mj = Tᵀ g_pin, at random
    configurations, to 1e-8 (the ghost masses of the massless links: 1e-9 kg)."""
    from bipedrl.model.dynamics import RobotModel

    rng = np.random.default_rng(seed)
    b = _plant("experiment=stand")
    m, d = b.plant.m, mujoco.MjData(b.plant.m)
    model = RobotModel(RobotParams())
    q = rng.uniform(-0.5, 0.5, 18)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)  # x, y, z, w
    pos = rng.normal(size=3)
    d.qpos[0:3] = pos
    d.qpos[3:7] = [quat[3], quat[0], quat[1], quat[2]]
    d.qpos[b.plant._qadr] = q
    mujoco.mj_forward(m, d)
    Mmj = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, Mmj)
    x = np.concatenate([pos, quat, q])
    Mp = _pinocchio_M(model, x)
    Mp = np.triu(Mp) + np.triu(Mp, 1).T
    # Pinocchio's joint order is URDF_JOINTS (checked by RobotModel); MuJoCo's, its dofs
    perm = np.concatenate([np.arange(6), b.plant._vadr])
    R = quat_to_matrix(quat)
    T = np.eye(24)
    T[0:3, 0:3] = R.T
    Mmj_p = Mmj[np.ix_(perm, perm)]
    assert np.abs(Mmj_p - T.T @ Mp @ T).max() < 1e-8 * max(1.0, np.abs(Mp).max())
    import pinocchio as pin

    g_pin = pin.computeGeneralizedGravity(model.model, model.data, x)
    assert np.abs(d.qfrc_bias[perm] - T.T @ g_pin).max() < 1e-7


def test_state_conventions_match_the_model() -> None:
    """The sensed State of a moving robot gives Pinocchio's corner positions and the pad's
    corner velocities of MuJoCo: the base twist convention (world ω, world v) is mapped."""
    from bipedrl.model.dynamics import RobotModel

    rng = np.random.default_rng(3)
    b = _plant("experiment=stand")
    init = b.init
    init.dq = rng.normal(0, 0.5, 18)
    init.base_lin_vel = rng.normal(0, 0.3, 3)
    init.base_ang_vel = rng.normal(0, 0.5, 3)
    b.plant.reset(init, pivot=b.pivot, sink=-0.05)  # in the air: no pad force
    s = b.plant.sense()
    model = RobotModel(RobotParams())
    model.update(s)
    assert np.abs(model.corner_pos - s.corner_points).max() < 1e-9
    _, v = b.plant.corner_kinematics()
    J = model.J_corners  # (2, 4, 3, 24) or similar: corner velocities = J v_pin
    _, v_pin = model.configuration(s)
    v_model = np.einsum("...j,j->...", J, v_pin).reshape(2, 4, 3)
    assert np.abs(v_model - v).max() < 1e-9


def test_standing_force_sum_is_weight(stand) -> None:
    fz, mg = stand["fz"], stand["mass"] * G
    assert fz[LAST_S].mean() == pytest.approx(mg, rel=5e-3)


def test_standing_zmp_is_com_projection(stand) -> None:
    d = stand["zmp"][LAST_S] - stand["com"][LAST_S, :2]
    assert np.isfinite(d).all()
    assert np.linalg.norm(d.mean(axis=0)) < 2e-3
    assert np.linalg.norm(d, axis=1).max() < 15e-3


@pytest.mark.parametrize("slope", [(5.0, 0.0), (3.0, 2.0), (0.0, -5.0)],
                         ids=lambda s: f"{s[0]:+.0f}_{s[1]:+.0f}")
def test_slope_forces_and_zmp(slope: tuple[float, float]) -> None:
    """The upright robot on the inclined plane: the ground-frame force sums are m·g·cos and
    m·g·sin within 1 %, no corner creeps 1 mm in 2 s, and the ZMP on the plane is the point
    below the COM (along gravity) within 2 mm on average."""
    g1, g2 = slope
    b = _plant("experiment=stand", f"terrain.slope_x_deg={g1}", f"terrain.slope_y_deg={g2}")
    p = b.plant
    init, q0 = M.slope_start(b, g1, g2)
    r = M.simulate(b, 2000, init=init, q0=q0, pivot=np.zeros(3), sink=0.0)
    R, n = p.R_gw, p.R_gw[:, 2]
    mg = p.mass * G
    half = slice(1000, None)
    Fg = r["cf"][half].sum(axis=(1, 2)).mean(axis=0) @ R  # ground frame
    expect = mg * (R.T @ np.array([0.0, 0.0, 1.0]))
    assert Fg[2] == pytest.approx(expect[2], rel=1e-2)
    assert np.linalg.norm(Fg[:2] - expect[:2]) < 1e-2 * max(np.hypot(*expect[:2]), 1.0)
    cg = r["cp"] @ R
    assert np.linalg.norm(cg[-1, ..., :2] - cg[0, ..., :2], axis=-1).max() < 1e-3
    com = r["com"][half]
    below = com - (com @ n / n[2])[:, None] * np.array([0.0, 0.0, 1.0])  # on the plane
    zmp = np.array([zmp_world(cp, F, n) for cp, F in zip(r["cp"][half], r["F"][half],
                                                          strict=True)])
    assert np.linalg.norm((zmp[:, :2] - below[:, :2]).mean(axis=0)) < 2e-3


def _lock(plant, q: np.ndarray) -> None:
    """Hold every joint at ``q``: a zero-width range, MuJoCo's own limit constraints (test
    only; the passive 'robot with its joints fixed' of issue 3)."""
    for name, qi in zip(URDF_JOINTS, q, strict=True):
        j = plant.m.joint(name).id
        plant.m.jnt_range[j] = [qi, qi]


def test_locked_robot_drop_never_gains_energy() -> None:
    """Joints locked, soles 2 cm above the ground: the energy (MuJoCo's kinetic + potential +
    the pads') never rises above its running minimum by more than 0.2 J after touch-down,
    free fall conserves it, and the drop's potential energy is dissipated."""
    b = _plant("experiment=stand")
    p = b.plant
    p.m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    _lock(p, b.init.q)
    p.reset(b.init, pivot=b.pivot, sink=-0.02)
    E, fz = [], []
    for _ in range(800):
        s = p.sense()  # mj_step1: energy of this state
        E.append(float(p.d.energy.sum()) + pad_energy(s.corner_points, p.R_gw, p.pad.params,
                                                      p.pad.state))
        fz.append(s.sole_forces.sum())
        p.apply(np.zeros(18))
        p.step()
    E, fz = np.array(E), np.array(fz)
    k = int(np.argmax(fz > 1.0))
    assert 0 < k < 200
    assert np.abs(np.diff(E[:k])).max() < 0.05
    after = E[k:]
    assert (after - np.minimum.accumulate(after)).max() < 0.2
    mg = p.mass * G
    assert after[-1] < after[0] - 0.8 * mg * 0.02
    assert fz.max() < 20 * mg


def test_topple_is_detected(tmp_path) -> None:
    """The topple push makes the MuJoCo robot fall too, and the run says so."""
    from bipedrl.experiment.run import run

    cfg = M.compose("experiment=topple", "sim=mujoco", "recording.progress=off")
    s = run(cfg, tmp_path, in_process_writer=True)
    assert s["status"] == "fell" and bool(s["fell"])
    assert cfg.disturbance.pushes[0].start < float(s["fall_time_s"]) < cfg.duration


def test_rigid_contact_stands() -> None:
    """contact=rigid on MuJoCo's own contact (corner spheres): the sensors sum to m·g and the
    ZMP is the COM projection within 5 mm on average. (MuJoCo's soft contact, solref 0.02 s,
    lets the robot rock slowly under the stand-in PD: ZMP − COM swings ±2 mm over seconds,
    measured; PyBullet's rigid stand settles to 0.2 mm.)"""
    b = _plant("experiment=stand", "contact=rigid")
    r = M.simulate(b, 1500)
    mg = b.plant.mass * G
    assert r["fz"][1000:].mean() == pytest.approx(mg, rel=5e-3)
    d = (r["zmp"][1000:] - r["com"][1000:, :2]).mean(axis=0)
    assert np.linalg.norm(d) < 5e-3


_CHECK = """
import sys, tempfile
from pathlib import Path
from bipedrl.config import compose
from bipedrl.experiment.build import build
b = build(compose(["experiment=stand", "sim={engine}"]), Path(tempfile.mkdtemp()))
b.plant.sense()
print("mujoco" in sys.modules, "pybullet" in sys.modules)
"""


_CHECK_CLI = """
import sys, tempfile
from bipedrl.cli import main
code = main(["run", "experiment=stand", "duration=0.02", "sim={engine}",
             "hydra.run.dir=" + tempfile.mkdtemp(), "recording.progress=off"])
print(code, "mujoco" in sys.modules, "pybullet" in sys.modules)
"""


@pytest.mark.parametrize("engine,loaded", [("pybullet", "False True"),
                                           ("mujoco", "True False")])
def test_an_engine_does_not_load_the_other(engine: str, loaded: str) -> None:
    """The plant alone, and a whole ``bipedrl run`` (its command line pre-imported PyBullet
    for every run once, MuJoCo's included)."""
    out = subprocess.run([sys.executable, "-c", _CHECK.format(engine=engine)],
                         capture_output=True, text=True, check=True, cwd=tempfile.gettempdir())
    assert out.stdout.split("\n")[-2] == loaded
    out = subprocess.run([sys.executable, "-c", _CHECK_CLI.format(engine=engine)],
                         capture_output=True, text=True, check=True, cwd=tempfile.gettempdir())
    assert out.stdout.split("\n")[-2] == "0 " + loaded


@pytest.mark.parametrize("height", [0.03, -0.02])
def test_ground_with_a_height_step(height: float) -> None:
    """MuJoCo's ground on a 3°/2° slope with a block (or pit): a ray cast along −n meets it
    at the block's height inside its outline and at the plane outside (the other bodies' fall
    contacts see the same step as the pads)."""
    from bipedrl.robot.frames import ground_rotation
    from bipedrl.robot.urdf import urdf_string
    from bipedrl.sim.ground import Block
    from bipedrl.sim.mujoco_plant import build_model

    R = ground_rotation(3.0, 2.0)
    n = R[:, 2]
    block = Block(0.3, 0.6, -0.2, 0.1, height)
    m = build_model(urdf_string(RobotParams()), 1e-3, R, 0.8, True, block)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)  # the robot at the origin, inside the outline's lane: move it up
    d.qpos[2] = 10.0
    mujoco.mj_forward(m, d)
    geomid = np.zeros(1, np.int32)
    for (x, y), want in (((0.45, -0.05), height), ((1.0, -0.05), 0.0), ((-0.5, 0.5), 0.0)):
        start = R @ np.array([x, y, 1.0])
        dist = mujoco.mj_ray(m, d, start, -n, None, 1, -1, geomid)
        assert dist == pytest.approx(1.0 - want, abs=1e-9), (x, y)


def test_a_blown_up_state_reads_nan() -> None:
    """MuJoCo resets its data after a huge acceleration; the plant must not hand the loop that
    rest pose as if nothing happened: it senses NaN (the loop's 'diverged')."""
    b = _plant("experiment=stand")
    p = b.plant
    M.reset_experiment(b)
    s = p.sense()
    assert np.isfinite(s.q).all()
    tau = np.zeros(18)
    tau[0] = 1e20  # N·m: an acceleration past MuJoCo's 1e10 limit
    p.apply(tau)
    p.step()
    s = p.sense()
    assert np.isnan(s.q).all() and np.isnan(s.base_pos).all()


def test_the_engines_agree_on_the_pads() -> None:
    """The same stand on the 3°/2° slope, 0.5 s on each engine under the stand-in controller:
    the pads are the same code and both engines integrate the same rigid bodies with one
    semi-implicit Euler step, so the sole forces agree to 0.02 N and the COM to 0.1 µm
    (measured: 1.2 mN and 12 nm; on the walks of issue 29, 1.4 N and 20 µm at most over
    11.7 s, the round-off of two algorithms grown by the walk)."""
    out = {}
    for engine in ("pybullet", "mujoco"):
        b = M.built(f"sim={engine}", "experiment=stand", "terrain.slope_x_deg=3",
                    "terrain.slope_y_deg=2")
        out[engine] = M.simulate(b, 500)
        b.plant.close()
    a, c = out["pybullet"], out["mujoco"]
    assert np.abs(a["F"] - c["F"]).max() < 0.02
    assert np.abs(a["com"] - c["com"]).max() < 1e-7
    assert np.abs(a["F"]).max() > 50.0  # standing on the pads, not in the air
