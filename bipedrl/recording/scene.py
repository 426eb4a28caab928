"""A ``foxglove.SceneUpdate`` of the robot and the ground, so ``log.mcap`` replays in Foxglove.

Each body is an entity locked to its ``/tf`` frame (the URDF link frame); the
ground is a thin cube in the ``world`` frame, inclined as in the run, and a height step under
a footstep one more cube (a block: sand; a pit: translucent red, the hollow below the plane).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bipedrl.robot.params import RobotParams

_ZERO_T = {"sec": 0, "nsec": 0}
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}


def _pose(xyz: tuple[float, float, float], quat: dict[str, float] | None = None) -> dict:
    return {"position": dict(zip("xyz", map(float, xyz), strict=True)),
            "orientation": quat or _IDENTITY}


def _entity(frame: str, cubes: list | None = None, cylinders: list | None = None) -> dict:
    return {"timestamp": _ZERO_T, "frame_id": frame, "id": f"body/{frame}", "lifetime": _ZERO_T,
            "frame_locked": True, "metadata": [], "arrows": [], "cubes": cubes or [],
            "spheres": [], "cylinders": cylinders or [], "lines": [], "triangles": [],
            "texts": [], "models": []}


def _rod(length: float, radius: float, down: bool, color: dict) -> dict:
    z = -length / 2 if down else length / 2
    return {"pose": _pose((0, 0, z)), "size": {"x": 2 * radius, "y": 2 * radius, "z": length},
            "bottom_scale": 1.0, "top_scale": 1.0, "color": color}


def scene_update(params: RobotParams, ground_quat: np.ndarray,
                 step: tuple[np.ndarray, np.ndarray, float] | None = None) -> dict[str, Any]:
    """The scene message (one, at t = 0). ``step``: a height step of the ground as (centre
    (3,) world, size (3,) along the ground axes, height), m."""
    L, g = params.links, params.geometry
    grey = {"r": 0.7, "g": 0.7, "b": 0.75, "a": 1.0}
    blue = {"r": 0.3, "g": 0.45, "b": 0.8, "a": 1.0}
    gq = dict(zip("xyzw", map(float, ground_quat), strict=True))
    ground = [{"pose": _pose((0, 0, 0), gq), "size": {"x": 20.0, "y": 20.0, "z": 0.002},
               "color": {"r": 0.55, "g": 0.6, "b": 0.55, "a": 1.0}}]
    if step is not None:
        centre, size, height = step
        ground.append({"pose": _pose(tuple(centre), gq),
                       "size": dict(zip("xyz", map(float, size), strict=True)),
                       "color": {"r": 0.75, "g": 0.65, "b": 0.45, "a": 1.0} if height > 0
                       else {"r": 0.8, "g": 0.2, "b": 0.2, "a": 0.4}})
    ents = [
        _entity("world", cubes=ground),
        _entity("pelvis", cylinders=[_rod(L["lower_trunk"].length, 0.09, False, blue)
                                     | {"pose": _pose((0, 0, 0))}]),
        _entity("upper_trunk", cylinders=[_rod(L["upper_trunk"].length, 0.14, False, blue)]),
        _entity("head", cylinders=[_rod(L["head"].length, 0.09, False, grey)]),
    ]
    for s in ("left", "right"):
        ents += [
            _entity(f"{s}_thigh", cylinders=[_rod(L["thigh"].length, 0.06, True, grey)]),
            _entity(f"{s}_shin", cylinders=[_rod(L["shin"].length, 0.045, True, grey)]),
            _entity(f"{s}_ankle", cylinders=[_rod(L["ankle"].length, 0.035, True, grey)]),
            _entity(f"{s}_foot", cubes=[{
                "pose": _pose(((g.l2 - g.l1) / 2, 0, -g.ankle_height / 2)),
                "size": {"x": g.l1 + g.l2, "y": g.l3, "z": g.ankle_height},
                "color": {"r": 0.25, "g": 0.25, "b": 0.3, "a": 1.0}}]),
            _entity(f"{s}_upper_arm", cylinders=[_rod(L["upper_arm"].length, 0.035, True, grey)]),
            _entity(f"{s}_forearm", cylinders=[_rod(L["forearm"].length, 0.03, True, grey)]),
        ]
    return {"deletions": [], "entities": ents}
