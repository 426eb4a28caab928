"""Generate the biped's URDF from :class:`~bipedrl.robot.params.RobotParams`.

The URDF is generated, never hand-written, so that the plant (exact parameters)
and the controller's model (possibly mis-estimated parameters) come from the
same code. Frames, at q = 0 (standing straight):

* ``pelvis`` is the floating base; its link frame sits at its centre of mass
  (so PyBullet's base frame, which is the inertial frame, and Pinocchio's root
  joint frame coincide: no COM-offset conversion is needed).
* leg: pelvis -hip_roll(x)- hip_roll_link -hip_yaw(z)- hip_yaw_link
  -hip_pitch(y)- thigh -knee(y)- shin -ankle_pitch(y)- ankle -ankle_roll(x)- foot.
  The two hip intermediate links are massless (the table gives none).
* the foot frame sits on the ankle-roll axis; the sole is ``ankle_height`` below.
* pelvis -waist_pitch(y)- waist_link -waist_roll(x)- upper_trunk =fixed= head;
  upper_trunk -shoulder(y)- upper_arm -elbow(y)- forearm.

Collision shapes: the four sole corners carry small spheres (the rigid-contact
configuration uses them; the footpad filters them out against the ground), and
every other body has a cylinder (urdfdom, which Pinocchio uses, has no capsule)
so a knee or the trunk touching the ground in a fall is a real contact that fall
detection can see.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from bipedrl.robot.joints import AXES, LIMITS
from bipedrl.robot.params import Link, RobotParams

AXIS_VEC = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}
CORNER_SPHERE_RADIUS = 0.005  # m, rigid-contact spheres at the sole corners
MASSLESS = Link("massless", 0.0, 0.0, (0.0, 0.0, 0.0))


def _inertial(link: Link, com: tuple[float, float, float]) -> str:
    ix, iy, iz = link.inertia
    return (
        f'<inertial><origin xyz="{com[0]:.6g} {com[1]:.6g} {com[2]:.6g}" rpy="0 0 0"/>'
        f'<mass value="{link.mass:.9g}"/>'
        f'<inertia ixx="{ix:.9g}" iyy="{iy:.9g}" izz="{iz:.9g}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial>"
    )


def _cylinder(radius: float, length: float, center_z: float, color: str) -> str:
    geo = f'<geometry><cylinder radius="{radius}" length="{max(length, 1e-3):.6g}"/></geometry>'
    origin = f'<origin xyz="0 0 {center_z:.6g}" rpy="0 0 0"/>'
    return (
        f'<visual>{origin}{geo}<material name="{color}"/></visual>'
        f"<collision>{origin}{geo}</collision>"
    )


def _link(name: str, link: Link, com: tuple[float, float, float], shapes: str = "") -> str:
    return f'<link name="{name}">{_inertial(link, com)}{shapes}</link>'


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, float, float],
           axis: str = "y", limit_name: str | None = None, effort: float = 1000.0) -> str:
    s = (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz[0]:.6g} {xyz[1]:.6g} {xyz[2]:.6g}" rpy="0 0 0"/>'
    )
    if kind == "revolute":
        lim = LIMITS[limit_name or name]
        s += (
            f'<axis xyz="{AXIS_VEC[axis]}"/>'
            f'<limit lower="{lim.lower}" upper="{lim.upper}" effort="{effort}" velocity="30"/>'
            '<dynamics damping="0" friction="0"/>'
        )
    return s + "</joint>"


def _foot(name: str, link: Link, params: RobotParams) -> str:
    g = params.geometry
    h = g.ankle_height
    com = ((g.l2 - g.l1) / 2, 0.0, -h / 2)
    box = (
        f'<origin xyz="{com[0]:.6g} 0 {com[2]:.6g}" rpy="0 0 0"/>'
        f'<geometry><box size="{g.l1 + g.l2:.6g} {g.l3:.6g} {h * 0.6:.6g}"/></geometry>'
    )
    shapes = f'<visual>{box}<material name="dark"/></visual>'
    r = CORNER_SPHERE_RADIUS
    for p in params.sole_sensor_positions():
        shapes += (
            f'<collision><origin xyz="{p[0]:.6g} {p[1]:.6g} {-h + r:.6g}" rpy="0 0 0"/>'
            f'<geometry><sphere radius="{r}"/></geometry></collision>'
        )
    return _link(name, link, com, shapes)


def urdf_string(params: RobotParams, name: str = "bipedrl_biped") -> str:
    """The URDF text of the biped for ``params``."""
    L = params.links
    g = params.geometry
    lt = L["lower_trunk"].length
    parts = [
        f'<?xml version="1.0"?><robot name="{name}">',
        '<material name="grey"><color rgba="0.7 0.7 0.75 1"/></material>',
        '<material name="dark"><color rgba="0.25 0.25 0.3 1"/></material>',
        '<material name="blue"><color rgba="0.3 0.45 0.8 1"/></material>',
        _link("pelvis", L["lower_trunk"], (0, 0, 0), _cylinder(0.09, lt * 0.4, 0.0, "blue")),
    ]
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        s = side
        th, sh, an = L["thigh"], L["shin"], L["ankle"]
        parts += [
            _joint(f"{s}_hip_roll", "revolute", "pelvis", f"{s}_hip_roll_link",
                   (0, sgn * g.hip_width / 2, -lt / 2), AXES["hip_roll"], "hip_roll"),
            _link(f"{s}_hip_roll_link", MASSLESS, (0, 0, 0)),
            _joint(f"{s}_hip_yaw", "revolute", f"{s}_hip_roll_link", f"{s}_hip_yaw_link",
                   (0, 0, 0), AXES["hip_yaw"], "hip_yaw"),
            _link(f"{s}_hip_yaw_link", MASSLESS, (0, 0, 0)),
            _joint(f"{s}_hip_pitch", "revolute", f"{s}_hip_yaw_link", f"{s}_thigh",
                   (0, 0, 0), AXES["hip_pitch"], "hip_pitch"),
            _link(f"{s}_thigh", th, (0, 0, -th.length / 2),
                  _cylinder(0.06, th.length - 0.14, -th.length / 2, "grey")),
            _joint(f"{s}_knee", "revolute", f"{s}_thigh", f"{s}_shin",
                   (0, 0, -th.length), AXES["knee"], "knee"),
            _link(f"{s}_shin", sh, (0, 0, -sh.length / 2),
                  _cylinder(0.045, sh.length - 0.12, -sh.length / 2, "grey")),
            _joint(f"{s}_ankle_pitch", "revolute", f"{s}_shin", f"{s}_ankle",
                   (0, 0, -sh.length), AXES["ankle_pitch"], "ankle_pitch"),
            _link(f"{s}_ankle", an, (0, 0, -an.length / 2)),
            _joint(f"{s}_ankle_roll", "revolute", f"{s}_ankle", f"{s}_foot",
                   (0, 0, -an.length), AXES["ankle_roll"], "ankle_roll"),
            _foot(f"{s}_foot", L["foot"], params),
        ]
    ut, hd, ua, fa = L["upper_trunk"], L["head"], L["upper_arm"], L["forearm"]
    parts += [
        _joint("waist_pitch", "revolute", "pelvis", "waist_link", (0, 0, lt / 2), "y"),
        _link("waist_link", MASSLESS, (0, 0, 0)),
        _joint("waist_roll", "revolute", "waist_link", "upper_trunk", (0, 0, 0), "x"),
        _link("upper_trunk", ut, (0, 0, ut.length / 2),
              _cylinder(0.14, ut.length - 0.2, ut.length / 2, "blue")),
        _joint("neck", "fixed", "upper_trunk", "head", (0, 0, ut.length)),
        _link("head", hd, (0, 0, hd.length / 2), _cylinder(0.09, 0.04, hd.length / 2, "grey")),
    ]
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        s = side
        parts += [
            _joint(f"{s}_shoulder", "revolute", "upper_trunk", f"{s}_upper_arm",
                   (0, sgn * g.shoulder_width / 2, ut.length - g.shoulder_drop), "y", "shoulder"),
            _link(f"{s}_upper_arm", ua, (0, 0, -ua.length / 2),
                  _cylinder(0.035, ua.length - 0.08, -ua.length / 2, "grey")),
            _joint(f"{s}_elbow", "revolute", f"{s}_upper_arm", f"{s}_forearm",
                   (0, 0, -ua.length), "y", "elbow"),
            _link(f"{s}_forearm", fa, (0, 0, -fa.length / 2),
                  _cylinder(0.03, fa.length - 0.06, -fa.length / 2, "grey")),
        ]
    parts.append("</robot>")
    return "\n".join(parts)


def write_urdf(params: RobotParams, path: str | Path) -> Path:
    """Write the URDF for ``params`` to ``path`` and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf_string(params))
    return path


def foot_sole_offset(params: RobotParams) -> np.ndarray:
    """(3,) position of the sole origin in the foot frame, m."""
    return np.array([0.0, 0.0, -params.geometry.ankle_height])


def urdf_link_names(params: RobotParams) -> list[str]:
    """``pelvis`` + the child link of every URDF joint in file order: the names PyBullet gives
    the links (``Biped.link_names``), so nominal and physics runs share ``/tf`` frames."""
    with tempfile.TemporaryDirectory() as d:
        root = ET.parse(write_urdf(params, Path(d) / "biped.urdf")).getroot()
    return ["pelvis"] + [j.find("child").get("link") for j in root.iter("joint")]  # type: ignore
