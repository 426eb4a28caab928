"""Invariants of the elastic footpad (Sect. 3.1, Fig. 1b): pure force law and passive bodies.

PyBullet is only the oracle integrator here: rigid bodies without any ground collision, the
pad forces applied with applyExternalForce at dt = 1 ms.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_kernels import spring_force

from bipedrl.robot.params import RobotParams
from bipedrl.sim.footpad import (
    FootpadParams,
    PadState,
    pad_energy,
    pad_forces,
    rocking_stiffness,
    static_deflection,
)

G = 9.81
M_ROBOT = 78.66  # kg, Table 1
H_COM = 1.14  # m above the sole
SOLE = RobotParams().sole_sensor_positions()  # (4, 3) sensors F1..F4 in the foot frame
PARAMS = FootpadParams()


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _two_feet(foot0: np.ndarray, lift: float = 1.0) -> np.ndarray:
    """(2, 4, 3) with foot 1 a copy of foot 0 lifted well out of contact."""
    return np.stack([foot0, foot0 + np.array([0.0, 0.3, lift])])


def test_never_pulls_and_zero_out_of_contact() -> None:
    rng = np.random.default_rng(0)
    st = PadState()
    for _ in range(200):
        p = rng.normal(0.0, 0.003, (2, 4, 3))
        v = rng.normal(0.0, 0.5, (2, 4, 3))  # fast lift-off included
        f, fn = pad_forces(p, v, np.eye(3), PARAMS, st)
        assert np.all(fn >= 0.0), "a pad must never pull the sole down"
        assert np.allclose(f[..., 2], fn)
        out = p[..., 2] >= 0.0
        assert np.all(f[out] == 0.0) and np.all(fn[out] == 0.0)
        assert np.all(st.in_contact == ~out)
        mag_t = np.hypot(f[..., 0], f[..., 1])
        assert np.all(mag_t <= PARAMS.mu * fn + 1e-9), "Coulomb cap violated"


@pytest.mark.parametrize("slope", [(0, 0.0), (0, np.radians(5.0)), (1, np.radians(-3.0))])
def test_static_load_sums_to_weight(slope: tuple[int, float]) -> None:
    """A flat sole at the static deflection of a load carries exactly that load, along n."""
    R = _rot(*slope)
    load = M_ROBOT * G
    d = static_deflection(PARAMS, load)
    foot = SOLE - np.array([0.0, 0.0, d])  # (4, 3) ground frame
    p = _two_feet(foot) @ R.T
    st = PadState()
    pad_forces(p, np.zeros_like(p), R, PARAMS, st)  # touch-down: anchors here
    f, fn = pad_forces(p, np.zeros_like(p), R, PARAMS, st)
    assert np.allclose(fn[0], load / 4, rtol=1e-12)
    assert np.allclose(f[0].sum(axis=0), load * R[:, 2], rtol=1e-12, atol=1e-9)
    assert np.all(st.stuck[0]) and not np.any(st.in_contact[1])
    # 0.8 mm standing on two feet, 1.4 mm on one (k = 1.25e5 N/m per corner).
    assert 1.0e-3 < d < 2.0e-3


def test_stiffening_keeps_deflection_below_thickness() -> None:
    t = PARAMS.thickness
    d10 = static_deflection(PARAMS, 10 * M_ROBOT * G)  # 10 body weights on one foot
    assert d10 < 0.5 * t
    assert np.isclose(float(spring_force(PARAMS, np.array(d10))), 10 * M_ROBOT * G / 4)
    dd = np.linspace(0.0, 0.99 * t, 1000)
    fs = spring_force(PARAMS, dd)
    assert np.all(np.diff(fs) > 0.0)
    assert fs[-1] > 100 * M_ROBOT * G / 4, "the sole must not bottom through at 100 m·g"
    assert np.all(fs <= PARAMS.k * dd / (1 - np.minimum(dd, 0.9 * t) / t) + 1e-9)


def test_stick_slip_and_reanchor() -> None:
    P = PARAMS
    d = 1e-3
    corner = np.array([0.0, 0.0, -d])
    p = _two_feet(np.tile(corner, (4, 1)))
    zero = np.zeros_like(p)
    st = PadState()
    pad_forces(p, zero, np.eye(3), P, st)
    fn0 = float(spring_force(P, np.array(d)))
    cap = P.mu * fn0
    # Stick: a small shift is resisted by the spring alone.
    small = 0.5 * cap / P.k_t
    q = p.copy()
    q[0, :, 0] += small
    f, fn = pad_forces(q, zero, np.eye(3), P, st)
    assert np.all(st.stuck[0])
    assert np.allclose(f[0, :, 0], -P.k_t * small)
    # Slip: a large shift saturates at μ·F_n and moves the anchor.
    big = 5.0 * cap / P.k_t
    q[0, :, 0] = big
    f, fn = pad_forces(q, zero, np.eye(3), P, st)
    assert not np.any(st.stuck[0])
    assert np.allclose(np.hypot(f[0, :, 0], f[0, :, 1]), P.mu * fn[0])
    assert np.allclose(f[0, :, 0], -P.mu * fn[0])
    assert np.allclose(P.k_t * (q[0, :, 0] - st.anchor[0, :, 0]), P.mu * fn[0])
    # Re-anchored: moving back by less than 2 cap/k_t sticks again to the NEW anchor.
    back = big - 1.0 * cap / P.k_t
    q[0, :, 0] = back
    f, fn = pad_forces(q, zero, np.eye(3), P, st)
    assert np.all(st.stuck[0])
    assert np.allclose(f[0, :, 0], -P.k_t * (back - st.anchor[0, :, 0]))
    # Lift-off forgets the anchor; touching down elsewhere anchors there.
    q[0, :, 2] = 0.01
    pad_forces(q, zero, np.eye(3), P, st)
    q[0, :, 2] = -d
    q[0, :, 0] = 0.2
    f, _ = pad_forces(q, zero, np.eye(3), P, st)
    assert np.allclose(st.anchor[0, :, 0], 0.2) and np.allclose(f[0, :, 0], 0.0)


def test_one_foot_static_stability_margin() -> None:
    """Issue 3: 4·k·(l3/2)² must exceed m·g·h_COM (k = 5e4 gave 720 < 880 N·m/rad)."""
    kx, ky = rocking_stiffness(PARAMS, SOLE)
    mgh = M_ROBOT * G * H_COM
    assert kx > 2.0 * mgh and ky > kx
    assert rocking_stiffness(FootpadParams(k=5e4), SOLE)[0] < mgh


# --------------------------------------------------------------------------- PyBullet oracle


def _simulate(mass: float, half: tuple[float, float, float], corners: np.ndarray, z0: float,
              steps: int, params: FootpadParams, load: float = 0.0,
              omega0: tuple[float, float, float] = (0.0, 0.0, 0.0),
              inertia: tuple[float, float, float] | None = None) -> dict[str, np.ndarray]:
    """A free rigid box (base frame at its COM; principal ``inertia`` in kg·m², default the
    box's own) on the pads under its 4 body-frame corners."""
    pb = pytest.importorskip("pybullet")
    cid = pb.connect(pb.DIRECT)
    try:
        pb.setGravity(0, 0, -G, physicsClientId=cid)
        pb.setTimeStep(1e-3, physicsClientId=cid)
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        body = pb.createMultiBody(mass, col, -1, [0, 0, z0], physicsClientId=cid)
        pb.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=cid)
        if inertia is not None:
            pb.changeDynamics(body, -1, localInertiaDiagonal=inertia, physicsClientId=cid)
        pb.resetBaseVelocity(body, [0, 0, 0], list(omega0), physicsClientId=cid)
        inertia = np.diag(pb.getDynamicsInfo(body, -1, physicsClientId=cid)[2])
        st = PadState()
        R_gw = np.eye(3)
        out: dict[str, list] = {k: [] for k in ("E", "z", "fz", "roll", "pitch", "dmax", "w")}
        for _ in range(steps):
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
            lin, ang = pb.getBaseVelocity(body, physicsClientId=cid)
            pos, lin, ang = np.array(pos), np.array(lin), np.array(ang)
            R = np.array(pb.getMatrixFromQuaternion(orn)).reshape(3, 3)
            r = corners @ R.T  # (4, 3)
            pc, vc = pos + r, lin + np.cross(ang, r)
            p2 = _two_feet(pc, lift=10.0)
            v2 = np.stack([vc, vc])
            e_pad = pad_energy(p2, R_gw, params, st)  # energy of the state before this step
            ke = 0.5 * mass * lin @ lin + 0.5 * ang @ (R @ inertia @ R.T) @ ang
            out["E"].append(ke + (mass * G + load) * pos[2] + e_pad)
            f, fn = pad_forces(p2, v2, R_gw, params, st)
            for i in range(4):
                pb.applyExternalForce(body, -1, f[0, i], pc[i], pb.WORLD_FRAME,
                                      physicsClientId=cid)
            if load:
                pb.applyExternalForce(body, -1, [0, 0, -load], pos, pb.WORLD_FRAME,
                                      physicsClientId=cid)
            pb.stepSimulation(physicsClientId=cid)
            out["z"].append(pos[2])
            out["fz"].append(fn[0].sum())
            out["roll"].append(np.arctan2(R[2, 1], R[2, 2]))
            out["pitch"].append(-np.arcsin(np.clip(R[2, 0], -1, 1)))
            out["dmax"].append(-pc[:, 2].min())
            out["w"].append(np.abs(ang).max())
        return {k: np.asarray(v) for k, v in out.items()}
    finally:
        pb.disconnect(cid)


BLOCK = dict(mass=20.0, half=(0.125, 0.06, 0.03))
BLOCK_CORNERS = np.array([[sx * 0.125, sy * 0.06, -0.03] for sx in (-1, 1) for sy in (-1, 1)])


def test_block_drop_energy_never_increases_and_settles() -> None:
    m = BLOCK["mass"]
    z0 = 0.03 + 0.02  # sole 2 cm above the ground
    res = _simulate(m, BLOCK["half"], BLOCK_CORNERS, z0, 1500, PARAMS)
    E, z, fz = res["E"], res["z"], res["fz"]
    touch = int(np.argmax(fz > 0.0))
    assert touch > 0
    e_drop = m * G * 0.02
    # No net energy gain over any interval after touch-down (symplectic wiggle allowed):
    gain = E[touch:] - np.minimum.accumulate(E[touch:])
    assert gain.max() < 2e-3 * e_drop, f"energy gain {gain.max():.2e} J"
    assert E[-1] < E[touch] - 0.9 * e_drop, "the impact must dissipate"
    d = static_deflection(PARAMS, m * G)
    assert abs((0.03 - z[-1]) - d) < 2e-6
    assert abs(fz[-100:].mean() - m * G) < 1e-3 * m * G
    assert fz.max() < 20 * m * G


#: Effective inertia of the light foot about its joint axes, kg·m²: roll = foot about the
#: ankle-roll axis (0.006 + 1.15·0.03²), pitch = foot + ankle link about the ankle-pitch axis,
#: yaw = the leg about the hip-yaw axis (the foot has no yaw joint of its own).
FOOT_INERTIA = (0.007, 0.036, 0.04)


@pytest.mark.parametrize("n_weights", [1.0, 3.6])
def test_light_foot_under_body_weight_is_stable_at_1ms(n_weights: float) -> None:
    """The light foot (1.15 + 1.53 kg) pressed by 1 and 3.6 robot weights (the issue's impact
    peak) must not chatter with the explicit 1 ms step: a kick decays, the load is carried."""
    m = 2.68
    corners = np.array([[x, y, -0.03] for x in (-0.08, 0.17) for y in (-0.06, 0.06)])
    corners[:, 0] -= 0.045  # body frame at the foot's COM
    load = n_weights * M_ROBOT * G
    d = static_deflection(PARAMS, load + m * G)
    res = _simulate(m, (0.125, 0.06, 0.03), corners, 0.03 - d, 600, PARAMS, load=load,
                    omega0=(3.0, 3.0, 1.0), inertia=FOOT_INERTIA)
    fz, w = res["fz"], res["w"]
    assert np.all(np.isfinite(fz))
    assert w[-50:].max() < 1e-3 * w[0], "rocking of the light foot must decay"
    assert abs(fz[-50:].mean() - (m * G + load)) < 1e-4 * (m * G + load)
    assert res["dmax"].max() < 1.2 * d + 1e-3


def _damping_ratio(theta: np.ndarray) -> float:
    """ζ from the logarithmic decrement of a free decay about 0: the peaks |θ| of successive
    half-cycles (between sign changes), two half-cycles = one period apart."""
    sign = np.signbit(theta)
    cuts = np.where(sign[1:] != sign[:-1])[0] + 1
    peaks = np.array([np.abs(s).max() for s in np.split(theta, cuts)[1:-1]])
    assert len(peaks) >= 3, "no oscillation to measure"
    dlog = float(np.mean(np.log(peaks[:-2] / peaks[2:])))
    return dlog / np.sqrt(4 * np.pi**2 + dlog**2)


def test_robot_on_one_foot_stands_and_rocking_is_damped() -> None:
    """A rigid 78.66 kg body, COM 1.14 m above one sole: stays up after a roll kick (static
    margin) and rocks with ζ ≥ 10 %; the issue-3 pad (k = 5e4) lets it topple."""
    half = (0.15, 0.2, 0.9)
    corners = np.hstack([SOLE[:, :2] - [0.045, 0.0], np.full((4, 1), -H_COM)])
    d = static_deflection(PARAMS, M_ROBOT * G)
    z0 = H_COM - d
    res = _simulate(M_ROBOT, half, corners, z0, 4000, PARAMS, omega0=(0.02, 0.0, 0.0))
    roll = res["roll"]
    assert np.abs(roll).max() < 0.02
    zeta = _damping_ratio(roll)
    assert zeta > 0.10, f"roll damping ratio {zeta:.3f}"
    soft = FootpadParams(k=5e4, lam=1e5, c0=0.0, k_m=1e-9, tau_m=1.0, thickness=1.0)
    res = _simulate(M_ROBOT, half, corners, H_COM - static_deflection(soft, M_ROBOT * G),
                    3000, soft, omega0=(0.02, 0.0, 0.0))
    r = np.abs(res["roll"])
    assert r[-1] > 5 * np.abs(roll).max() and r[-1] == r.max(), "k = 5e4 must tip over"


def test_loop_and_vectorised_forms_agree() -> None:
    """The fast per-corner loop and the numpy form are the same law (seeded random states
    on an inclined ground, corners in and out of contact, sticking and slipping)."""
    from reference_kernels import pad_forces_vectorised

    from bipedrl.robot.frames import ground_rotation

    rng = np.random.default_rng(1)
    R = ground_rotation(3.0, -2.0)
    st_a, st_b = PadState(), PadState()
    for _ in range(300):
        p = rng.normal(size=(2, 4, 3)) * 0.1
        p[..., 2] = 0.0
        p = p @ R.T - rng.uniform(-0.003, 0.003, (2, 4, 1)) * R[:, 2]
        v = rng.normal(size=(2, 4, 3)) * 0.05
        fa, na = pad_forces(p, v, R, PARAMS, st_a)
        fb, nb = pad_forces_vectorised(p, v, R, PARAMS, st_b)
        np.testing.assert_allclose(fa, fb, atol=1e-9)
        np.testing.assert_allclose(na, nb, atol=1e-9)
        np.testing.assert_allclose(st_a.anchor, st_b.anchor, atol=1e-12)
        np.testing.assert_allclose(st_a.e_m, st_b.e_m, atol=1e-15)
        assert (st_a.stuck == st_b.stuck).all() and (st_a.in_contact == st_b.in_contact).all()
