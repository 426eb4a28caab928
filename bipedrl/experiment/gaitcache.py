"""Plans are deterministic and take ~2 s: keep them on disk, keyed by what determines them.

The key hashes the robot parameters, the gait config and the source of the code that plans
(the gait package, the kinematic model and the URDF generator), so a change of either
replans. ``BIPEDRL_CACHE=0`` disables the cache; ``BIPEDRL_CACHE_DIR`` moves it (default
``~/.cache/bipedrl``).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

from bipedrl.gait.config import GaitConfig
from bipedrl.gait.nominal import NominalGait, plan
from bipedrl.recording.gaitfile import load_gait, save_gait
from bipedrl.robot.params import RobotParams

_PKG = Path(__file__).resolve().parent.parent
_SOURCES = (*sorted((_PKG / "gait").glob("*.py")), _PKG / "model" / "kinematics.py",
            _PKG / "robot" / "urdf.py")


def _key(params: RobotParams, cfg: GaitConfig) -> str:
    h = hashlib.sha256(repr(params).encode() + repr(cfg).encode())
    for src in _SOURCES:
        h.update(src.read_bytes())
    return h.hexdigest()[:20]


def plan_cached(params: RobotParams, cfg: GaitConfig) -> NominalGait:
    """:func:`~bipedrl.gait.nominal.plan`, from the disk cache when the same plan was made."""
    if os.environ.get("BIPEDRL_CACHE", "1") == "0":
        return plan(params, cfg)
    root = Path(os.environ.get("BIPEDRL_CACHE_DIR", Path.home() / ".cache" / "bipedrl"))
    path = root / "gait" / f"{_key(params, cfg)}.npz"
    if path.is_file():
        return load_gait(path)
    gait = plan(params, cfg)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_gait(gait, path, compress=False)
    return gait
