"""The robot of Table 1 as built: masses, physical inertias, joints and the paper's numbering,
and the generated URDF loading in Pinocchio and PyBullet (issue 2, used by issue 3)."""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from bipedrl.robot.joints import URDF_JOINTS, from_paper, paper_names, paper_to_urdf, to_paper
from bipedrl.robot.params import INERTIA_FIXES, TABLE1_PRINTED, Link, RobotParams
from bipedrl.robot.urdf import urdf_string, write_urdf

TABLE1_TOTAL_KG = 78.66  # Σ (count × mass) of Table 1 as printed


@pytest.fixture(scope="module")
def urdf(tmp_path_factory) -> str:
    return str(write_urdf(RobotParams(), tmp_path_factory.mktemp("robot") / "robot.urdf"))


def _tensors(text: str) -> dict[str, tuple[float, float, float, float]]:
    """link -> (mass, ixx, iyy, izz) of every <inertial> of the URDF text."""
    out = {}
    for link in ET.fromstring(text).iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        i = inertial.find("inertia").attrib  # type: ignore[union-attr]
        assert all(float(i[k]) == 0.0 for k in ("ixy", "ixz", "iyz")), link.get("name")
        out[link.get("name")] = (float(inertial.find("mass").get("value")),  # type: ignore
                                 float(i["ixx"]), float(i["iyy"]), float(i["izz"]))
    return out


def test_total_mass_is_table1() -> None:
    p = RobotParams()
    assert p.total_mass() == pytest.approx(TABLE1_TOTAL_KG, abs=1e-9)
    masses = _tensors(urdf_string(p))
    assert sum(m for m, *_ in masses.values()) == pytest.approx(TABLE1_TOTAL_KG, abs=1e-6)


def test_pybullet_body_mass_and_inertias(urdf) -> None:
    pb = pytest.importorskip("pybullet")
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(urdf, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        n = pb.getNumJoints(body, physicsClientId=cid)
        info = [pb.getDynamicsInfo(body, i, physicsClientId=cid) for i in range(-1, n)]
        assert sum(d[0] for d in info) == pytest.approx(TABLE1_TOTAL_KG, abs=1e-6)
        # Loaded as written: PyBullet zeroes a non-physical tensor silently, so compare each.
        names = ["pelvis"] + [pb.getJointInfo(body, i, physicsClientId=cid)[12].decode()
                              for i in range(n)]
        tensors = _tensors(open(urdf).read())
        for name, d in zip(names, info, strict=True):
            m, ixx, iyy, izz = tensors[name]
            assert d[0] == pytest.approx(m, abs=1e-9), name
            assert np.allclose(d[2], (ixx, iyy, izz), atol=1e-9), (name, d[2])
        revolute = [i for i in range(n)
                    if pb.getJointInfo(body, i, physicsClientId=cid)[2] == pb.JOINT_REVOLUTE]
        assert len(revolute) == 18
        assert {pb.getJointInfo(body, i, physicsClientId=cid)[1].decode() for i in revolute} \
            == set(URDF_JOINTS)
    finally:
        pb.disconnect(cid)


def test_every_generated_tensor_is_physical() -> None:
    for name, (m, ix, iy, iz) in _tensors(urdf_string(RobotParams())).items():
        if m == 0.0:
            assert ix == iy == iz == 0.0, name  # massless hip links
            continue
        for a, b, c in itertools.permutations((ix, iy, iz)):
            assert a + b >= c, (name, ix, iy, iz)
        assert min(ix, iy, iz) > 0.0, name


def test_printed_ankle_and_forearm_break_the_triangle_inequality() -> None:
    """Why the two tensors were changed: as printed they cannot belong to a rigid body."""
    bad = {n for n, link in TABLE1_PRINTED.items() if link.mass > 0 and not link.is_physical()}
    assert bad == {"ankle", "forearm"} == set(INERTIA_FIXES)
    for name, fixed in INERTIA_FIXES.items():
        assert Link(name, 0.0, 1.0, fixed).is_physical()
        # Minimal: one principal moment changed.
        changed = np.flatnonzero(np.array(fixed) != np.array(TABLE1_PRINTED[name].inertia))
        assert len(changed) == 1, name


def test_eighteen_revolute_joints_in_urdf_order() -> None:
    root = ET.fromstring(urdf_string(RobotParams()))
    rev = [j.get("name") for j in root.iter("joint") if j.get("type") == "revolute"]
    assert len(rev) == 18 and set(rev) == set(URDF_JOINTS) and len(set(URDF_JOINTS)) == 18


@pytest.mark.parametrize("support", ["left", "right"])
def test_paper_numbering_round_trip(support: str) -> None:
    names = paper_names(support)  # type: ignore[arg-type]
    assert sorted(names) == sorted(URDF_JOINTS)
    # Fig. 1: 1 ankle roll, 2 ankle pitch, 3 knee, 4 hip pitch, 5 hip yaw, 6 hip roll of the
    # support leg; 7–12 the swing leg; 13 waist pitch, 14 waist roll.
    other = "right" if support == "left" else "left"
    kinds = ["ankle_roll", "ankle_pitch", "knee", "hip_pitch", "hip_yaw", "hip_roll"]
    assert names[:6] == [f"{support}_{k}" for k in kinds]
    assert names[6:12] == [f"{other}_{k}" for k in kinds]
    assert names[12:14] == ["waist_pitch", "waist_roll"]
    x = np.arange(18.0) + 0.5  # (18,) URDF order
    p = to_paper(x, support)  # type: ignore[arg-type]
    for i, n in enumerate(names):
        assert p[i] == x[URDF_JOINTS.index(n)]
    assert np.array_equal(from_paper(p, support), x)  # type: ignore[arg-type]
    X = np.random.default_rng(0).normal(size=(5, 18))  # batched (…, 18)
    assert np.array_equal(from_paper(to_paper(X, support), support), X)  # type: ignore
    assert sorted(paper_to_urdf(support)) == list(range(18))  # type: ignore[arg-type]


def test_support_swap_exchanges_the_legs() -> None:
    x = np.arange(18.0)
    pl, pr = to_paper(x, "left"), to_paper(x, "right")
    assert np.array_equal(pl[:6], pr[6:12]) and np.array_equal(pl[6:12], pr[:6])
    assert np.array_equal(pl[12:14], pr[12:14])
    assert np.array_equal(pl[14:16], pr[16:18]) and np.array_equal(pl[16:18], pr[14:16])


def test_urdf_loads_in_pinocchio_with_same_mass(urdf) -> None:
    pin = pytest.importorskip("pinocchio")
    model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
    assert model.nq == 7 + 18 and model.nv == 6 + 18
    names = [model.names[i] for i in range(2, model.njoints)]
    assert set(names) == set(URDF_JOINTS)
    data = model.createData()
    q = pin.neutral(model)
    pin.computeTotalMass(model, data)
    assert pin.computeTotalMass(model) == pytest.approx(TABLE1_TOTAL_KG, abs=1e-6)
    pin.crba(model, data, q)
    M = np.triu(data.M) + np.triu(data.M, 1).T
    assert np.linalg.eigvalsh(M).min() > 0.0  # positive definite: every body is physical
