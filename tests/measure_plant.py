"""Measurements of the plant (issue 3, "What it must show"), shared by tests/test_plant.py.

Run ``python tests/measure_plant.py`` to print the numbers; pytest does not collect this file
(no ``test_`` prefix). Every helper drives :class:`bipedrl.sim.biped.Biped` through
:func:`bipedrl.experiment.build` and its public interface (reset / sense / apply / step);
PyBullet is touched directly only to lock the joints of the passive robot (an oracle set-up,
never the plant's own code). Units SI.
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bipedrl.balance.zmp import zmp_world
from bipedrl.config import Config, register, to_typed
from bipedrl.experiment.build import Built, build
from bipedrl.gait.reference import StandReference
from bipedrl.robot.frames import matrix_to_quat, quat_to_matrix
from bipedrl.robot.joints import URDF_JOINTS
from bipedrl.sim.footpad import pad_energy
from bipedrl.state import InitialState

G = 9.81  # m/s², as in the plant
SLOPES = [(3.0, 2.0), (-3.0, 2.0), (5.0, 0.0), (0.0, -5.0), (-5.0, 0.0)]
"""(γ1, γ2) in degrees for the slope checks (issue 3, item 2)."""


def compose(*overrides: str) -> Config:
    """The typed config the CLI would build for ``bipedrl run <overrides>``."""
    from hydra import compose as hcompose
    from hydra import initialize_config_dir

    from bipedrl.config import conf_dir

    register()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return to_typed(hcompose(config_name="config", overrides=list(overrides)))


def slope_start(b: Built, slope_x_deg: float, slope_y_deg: float
                ) -> tuple[InitialState, np.ndarray]:
    """(init in the plant's flat-ground coordinates, q0 (18,)) of an upright robot (pelvis
    level) standing with both soles flat on the inclined plane, the pads at their static
    deflection.

    The ankles pitch and roll so that the soles follow the slope, and the knee of the uphill
    leg (γ2) bends (hip and ankle pitch by −half of it) so that both soles lie in the one
    plane; solved by Gauss–Newton on the sole poses of the plant's own kinematics. (The
    ``stand`` experiment instead rotates the whole robot with the ground: on γ1 = +5° its COM
    lies 1.14·sin 5° = 0.10 m behind the ankle, beyond the 0.08 m heel, and it falls
    backwards; on γ2 = ±5° it leans 0.10 m sideways, over one foot. That is the stand
    reference, not the pads, so the pad checks use this upright placement.)
    Use with ``plant.reset(init, pivot=np.zeros(3), sink=0.0)``.
    """
    plant = b.plant
    n = plant.R_gw[:, 2]
    bent = "left" if slope_y_deg > 0 else "right"
    J = {name: URDF_JOINTS.index(name) for name in URDF_JOINTS}

    def posture(x: np.ndarray) -> np.ndarray:
        q = b.init.q.copy()
        q[J[f"{bent}_knee"]] += x[0]
        q[J[f"{bent}_hip_pitch"]] -= x[0] / 2
        q[J[f"{bent}_ankle_pitch"]] -= x[0] / 2
        for i, side in enumerate(("left", "right")):
            q[J[f"{side}_ankle_pitch"]] += x[1 + 2 * i]
            q[J[f"{side}_ankle_roll"]] += x[2 + 2 * i]
        return q

    def residual(x: np.ndarray) -> np.ndarray:
        (pl, Rl), (pr, Rr) = plant.sole_pose_in_base(posture(x))
        return np.concatenate([Rl[:2, 2] - n[:2], Rr[:2, 2] - n[:2], [10 * n @ (pl - pr)]])

    x = np.zeros(5)
    # leg shortening (thigh + shin)(1 − cos(k/2)) = lift of the uphill sole 2·(y_hip)·tan γ2
    lift = b.plant.params.geometry.hip_width * abs(np.tan(np.radians(slope_y_deg)))
    x[0] = 2 * np.arccos(1 - lift / 0.86)
    for _ in range(30):
        r = residual(x)
        if np.abs(r).max() < 1e-10:
            break
        Jm = np.empty((5, 5))
        for j in range(5):
            e = np.zeros(5)
            e[j] = 1e-5  # PyBullet's link positions are not exact to 1e-9 m
            Jm[:, j] = (residual(x + e) - residual(x - e)) / 2e-5
        dx = np.linalg.lstsq(Jm, r, rcond=None)[0]
        x = x - dx * min(1.0, 0.05 / np.abs(dx).max())  # damped Gauss–Newton
    q = posture(x)
    (p_s, R_s), (p_r, R_r) = plant.sole_pose_in_base(q)
    assert np.allclose(R_s[:, 2], n, atol=1e-7) and np.allclose(R_r[:, 2], n, atol=1e-7)
    assert abs(n @ (p_s - p_r)) < 1e-7, "soles not in one plane"
    sink = plant.pad.static_deflection(plant.mass * G * n[2], 8) if plant.pad else 0.0
    z = (-sink - n @ p_s) / n[2]  # pelvis at (0, 0, z): left sole origin at −sink along n
    pos = np.array([0.0, 0.0, z])
    R_gw = plant.R_gw
    # reset() maps a flat-ground state through R_gw about the origin: hand it R_gwᵀ·(pose).
    init = InitialState(q=q, dq=np.zeros(18), base_pos=R_gw.T @ pos,
                        base_quat=matrix_to_quat(R_gw.T), base_lin_vel=np.zeros(3),
                        base_ang_vel=np.zeros(3))
    return init, q


def simulate(b: Built, n: int, init: InitialState | None = None, q0: np.ndarray | None = None,
             pivot: np.ndarray | None = None, sink: float | None = None,
             controller: bool = True, energy: bool = False) -> dict[str, np.ndarray]:
    """Run ``n`` steps of the plant under the stand-in controller of ``b`` (holding ``q0``,
    default the stand posture) and record per step (before the step, at the sensed state):
    t, fz (n,), F (n, 2, 4), corner forces (n, 2, 4, 3) and points (n, 2, 4, 3), ZMP (n, 2),
    COM (n, 3), deflection (n,) (mean over loaded corners), and with ``energy`` the
    mechanical energy (n,) J = kinetic + m·g·z_COM + pad energy."""
    plant = b.plant
    ref = b.reference.at(0) if q0 is None else StandReference(q0).at(0)
    if q0 is not None:
        ref = dataclasses.replace(ref, zmp0=np.zeros(2))
    kw = {}
    if init is None and sink is None and hasattr(b, "tilt"):
        kw["tilt"] = b.tilt  # the experiment's own pad preload (sink and tilt)
    plant.reset(b.init if init is None else init,
                pivot=getattr(b, "pivot", None) if pivot is None else pivot,
                sink=b.sink if sink is None else sink, **kw)
    nrm = plant.R_gw[:, 2]
    out: dict[str, list] = {k: [] for k in ("t", "F", "cf", "cp", "zmp", "com", "defl", "E")}
    if energy:
        inertia = _link_inertias(plant)
    for _ in range(n):
        s = plant.sense()
        out["t"].append(s.t)
        out["F"].append(s.sole_forces)
        out["cf"].append(s.corner_forces)
        out["cp"].append(s.corner_points)
        out["zmp"].append(zmp_world(s.corner_points, s.sole_forces, nrm))
        out["com"].append(plant.com())
        out["defl"].append(plant.pad.mean_deflection() if plant.pad is not None else np.nan)
        if energy:
            out["E"].append(mechanical_energy(plant, inertia, s.corner_points))
        if controller:
            plant.apply(b.controller.torques(s, ref))
        plant.step()
    res = {k: np.asarray(v) for k, v in out.items()}
    res["fz"] = res["F"].sum(axis=(1, 2))
    return res


def _link_inertias(plant) -> list[tuple[float, np.ndarray]]:
    pb, c = plant.pb, plant.cid
    out = []
    for i in range(-1, plant.n_links):
        info = pb.getDynamicsInfo(plant.robot, i, physicsClientId=c)
        out.append((info[0], np.asarray(info[2])))
    return out


def mechanical_energy(plant, inertia: list[tuple[float, np.ndarray]],
                      corner_points: np.ndarray) -> float:
    """Kinetic + gravitational (m·g·z of every link COM) + pad elastic energy, J, of the state
    last read by ``plant.sense()``."""
    pb, c = plant.pb, plant.cid
    lin, ang = pb.getBaseVelocity(plant.robot, physicsClientId=c)
    pos, quat = plant._base
    links = pb.getLinkStates(plant.robot, list(range(plant.n_links)), computeLinkVelocity=1,
                             computeForwardKinematics=1, physicsClientId=c)
    states = [(pos, quat, lin, ang)] + [(s[0], s[1], s[6], s[7]) for s in links]
    E = 0.0
    for (m, I), (p, qc, v, w) in zip(inertia, states, strict=True):
        R = quat_to_matrix(np.asarray(qc))
        v, w = np.asarray(v), np.asarray(w)
        Iw = R @ np.diag(I) @ R.T
        E += 0.5 * m * v @ v + 0.5 * w @ Iw @ w + m * G * p[2]
    if plant.pad is not None:
        E += pad_energy(corner_points, plant.R_gw, plant.pad.params, plant.pad.state)
    return float(E)


def lock_joints(plant, q: np.ndarray, force: float = 5e4) -> None:
    """Hold every joint at ``q`` with PyBullet's own POSITION_CONTROL motors (implicit
    constraints: the passive 'robot with its joints fixed' of issue 3, item 3). Test only."""
    pb = plant.pb
    pb.setJointMotorControlArray(plant.robot, plant.joint_ids, pb.POSITION_CONTROL,
                                 targetPositions=list(map(float, q)),
                                 targetVelocities=[0.0] * len(q),
                                 forces=[force] * len(q), positionGains=[1.0] * len(q),
                                 velocityGains=[1.0] * len(q), physicsClientId=plant.cid)


def passive_drop(b: Built, n: int, height: float = 0.02) -> dict[str, np.ndarray]:
    """The robot with its joints locked, dropped from ``height`` (sole above the ground)."""
    plant = b.plant
    q = b.init.q
    plant.reset(b.init, pivot=b.pivot, sink=-height)  # type: ignore[attr-defined]
    lock_joints(plant, q)
    inertia = _link_inertias(plant)
    E, fz, com = [], [], []
    for _ in range(n):
        s = plant.sense()
        E.append(mechanical_energy(plant, inertia, s.corner_points))
        fz.append(s.sole_forces.sum())
        com.append(plant.com())
        # Plant.step() would overwrite the motors with TORQUE_CONTROL (zero torque): drive the
        # pads and the physics here, exactly as Plant.step() does with the pad.
        plant.apply_pad_forces(s.corner_points, s.corner_forces, s.sole_forces)
        plant._pending = False
        plant.pb.stepSimulation(physicsClientId=plant.cid)
    return {"E": np.array(E), "fz": np.array(fz), "com": np.array(com)}


def reset_experiment(b: Built) -> None:
    """Reset the plant exactly as the experiment loop does (with the pad preload if any)."""
    kw = {"tilt": b.tilt} if hasattr(b, "tilt") else {}  # type: ignore[attr-defined]
    b.plant.reset(b.init, pivot=b.pivot, sink=b.sink, **kw)  # type: ignore[attr-defined]


# The plants' URDFs of built() without an ``out``: one folder for the process, removed at its
# exit (a mkdtemp per call left ~500 folders in /tmp over a few test sessions).
_SCRATCH = tempfile.TemporaryDirectory(prefix="bipedrl_mp_")


def built(*overrides: str, out: Path | None = None) -> Built:
    cfg = compose(*overrides)
    return build(cfg, Path(out or tempfile.mkdtemp(dir=_SCRATCH.name)))


def step_us(contact: str, steps: int = 2000) -> float:
    """µs per plant step (pad forces + applyExternalForce + stepSimulation, or the rigid
    contact read-out), constant torques, sense() excluded."""
    b = built("experiment=stand", f"contact={contact}")
    p = b.plant
    reset_experiment(b)
    p.apply(b.controller.torques(p.sense(), b.reference.at(0)))
    t0 = time.perf_counter()
    for _ in range(steps):
        p.step()
    us = 1e6 * (time.perf_counter() - t0) / steps
    p.close()
    return us


def main() -> None:
    np.set_printoptions(precision=4, suppress=True)
    b = built("experiment=stand")
    m = b.plant.mass
    mg = m * G
    r = simulate(b, 2000)
    last = slice(1000, None)
    d = np.linalg.norm(r["zmp"] - r["com"][:, :2], axis=1)
    print(f"robot mass {m:.4f} kg, m·g = {mg:.3f} N")
    print(f"1. stand 2 s: mean fz (last 1 s) = {r['fz'][last].mean():.3f} N, "
          f"rel. error {r['fz'][last].mean() / mg - 1:+.2e}; max |fz/mg − 1| "
          f"{np.abs(r['fz'][last] / mg - 1).max():.2e}")
    dm = (r["zmp"] - r["com"][:, :2])[last].mean(axis=0)
    print(f"   ZMP − COM (last 1 s): |mean vector| {1e3 * np.linalg.norm(dm):.3f} mm, mean |.| "
          f"{1e3 * d[last].mean():.3f} mm, max |.| {1e3 * d[last].max():.3f} mm")
    print(f"   pad deflection {1e3 * r['defl'][-1]:.3f} mm "
          f"(static formula {1e3 * b.plant.pad.static_deflection(mg, 8):.3f})")
    b.plant.close()
    for g1, g2 in SLOPES:
        s = slope_check(g1, g2)
        print(f"2. slope γ1={g1:+.0f}° γ2={g2:+.0f}°: N/(m g cos) − 1 = {s['normal']:+.2e}, "
              f"|T|/(m g sin) − 1 = {s['tangent']:+.2e}, tangent direction error "
              f"{s['tangent_dir_N']:.3f} N, creep {1e3 * s['creep']:.4f} mm")
    b = built("experiment=stand")
    pd_ = passive_drop(b, 800)
    b.plant.close()
    dE = np.diff(pd_["E"][_touchdown(pd_["fz"]):])
    print(f"3. passive locked robot, 2 cm drop: peak fz {pd_['fz'].max() / mg:.2f} m·g, "
          f"max energy increase per step after touch-down {dE.max():.4f} J, "
          f"E(end) − E(touch-down) {pd_['E'][-1] - pd_['E'][_touchdown(pd_['fz'])]:.3f} J")
    dr = drop_with_controller()
    print(f"   stand-in controller, 2 cm drop: peak fz {dr['peak'] / mg:.2f} m·g, COM z "
          f"peak-to-peak first 0.5 s {1e3 * dr['com_first']:.3f} mm, last 0.5 s "
          f"{1e3 * dr['com_last']:.3f} mm; ZMP x p-p first {1e3 * dr['zmp_first']:.2f} mm, "
          f"last {1e3 * dr['zmp_last']:.2f} mm")
    with tempfile.TemporaryDirectory() as tmp:
        from bipedrl.experiment.run import run

        s = run(compose("experiment=topple", "recording.progress=off"), tmp,
                in_process_writer=True)
        print(f"4. topple: status {s['status']}, fell {s['fell']}, fall_time_s {s['fall_time_s']}")
    rf = rigid_vs_footpad()
    print(f"6. static ZMP rigid {1e3 * rf['rigid']} mm, footpad {1e3 * rf['footpad']} mm, "
          f"|Δ| {1e3 * rf['diff']:.3f} mm")
    print(f"7. plant step: footpad {step_us('footpad'):.0f} µs, rigid {step_us('rigid'):.0f} µs")


def _touchdown(fz: np.ndarray) -> int:
    return int(np.argmax(fz > 1.0))


def slope_check(g1: float, g2: float, steps: int = 2000) -> dict[str, float]:
    """Forces and creep of the upright robot standing ``steps`` on the slope (γ1, γ2)."""
    b = built("experiment=stand", f"terrain.slope_x_deg={g1}", f"terrain.slope_y_deg={g2}")
    p = b.plant
    init, q0 = slope_start(b, g1, g2)
    r = simulate(b, steps, init=init, q0=q0, pivot=np.zeros(3), sink=0.0)
    R = p.R_gw
    mg = p.mass * G
    half = slice(steps // 2, None)
    Fg = r["cf"][half].sum(axis=(1, 2)).mean(axis=0) @ R  # (3,) mean total force, ground frame
    expect = mg * (R.T @ np.array([0.0, 0.0, 1.0]))  # balances gravity: m·g·R_gwᵀ e_z
    cos = expect[2] / mg
    sin = np.hypot(*expect[:2]) / mg
    cg = r["cp"] @ R  # (n, 2, 4, 3) corners in the ground frame
    creep = float(np.linalg.norm(cg[-1, ..., :2] - cg[0, ..., :2], axis=-1).max())
    p.close()
    return {"normal": Fg[2] / (mg * cos) - 1,
            "tangent": np.hypot(*Fg[:2]) / (mg * sin) - 1 if sin > 0 else np.nan,
            "tangent_dir_N": float(np.linalg.norm(Fg[:2] - expect[:2])),
            "creep": creep, "fell": bool(r["com"][-1, 2] < r["com"][0, 2] - 0.02)}


def drop_with_controller(steps: int = 1500, height: float = 0.02) -> dict[str, float]:
    """The whole robot under the stand-in controller dropped from ``height``: peak force and
    peak-to-peak COM height / ZMP x over the first and the last 0.5 s after touch-down."""
    b = built("experiment=stand")
    r = simulate(b, steps, sink=-height)
    b.plant.close()
    k = _touchdown(r["fz"])
    w = int(0.5 / 1e-3)
    after = slice(k, None)
    z = r["com"][after, 2]
    zx = r["zmp"][after, 0]

    def pp(x: np.ndarray) -> float:
        x = x[np.isfinite(x)]
        return float(x.max() - x.min()) if x.size else float("nan")

    return {"peak": float(r["fz"].max()), "touchdown_s": k * 1e-3,
            "com_first": pp(z[:w]), "com_last": pp(z[-w:]),
            "zmp_first": pp(zx[:w]), "zmp_last": pp(zx[-w:]), "n_after": len(z)}


def rigid_vs_footpad(steps: int = 1500) -> dict[str, np.ndarray | float]:
    """Static ZMP (mean over the last 0.5 s of a 1.5 s stand) with both contacts."""
    out: dict[str, np.ndarray | float] = {}
    for contact in ("rigid", "footpad"):
        b = built("experiment=stand", f"contact={contact}")
        r = simulate(b, steps)
        b.plant.close()
        out[contact] = np.nanmean(r["zmp"][-500:], axis=0)
        out[f"com_{contact}"] = r["com"][-500:].mean(axis=0)
        if contact == "footpad":
            from bipedrl.sim.footpad import rocking_stiffness

            mg = b.plant.mass * G
            _, ky = rocking_stiffness(b.plant.pad.params, b.plant.params.sole_sensor_positions(),
                                      mg / 2)
            out["pitch_stiffness"] = 2 * ky  # N·m/rad, both soles
            out["corner_centroid_x"] = float(r["cp"][-1, :, :, 0].mean())
    out["diff"] = float(np.linalg.norm(out["rigid"] - out["footpad"]))  # type: ignore[operator]
    return out


if __name__ == "__main__":
    sys.exit(main())
