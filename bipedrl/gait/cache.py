"""Plans are deterministic and take ~2 s: keep them on disk, keyed by what determines them.

The key hashes the robot parameters, the gait config and the source of the gait package, so
a change of either replans. ``BIPEDRL_CACHE=0`` disables the cache; ``BIPEDRL_CACHE_DIR``
moves it (default ``~/.cache/bipedrl``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path

import numpy as np

from bipedrl.gait.config import GaitConfig
from bipedrl.gait.nominal import NominalGait, plan
from bipedrl.robot.params import RobotParams


def _key(params: RobotParams, cfg: GaitConfig) -> str:
    h = hashlib.sha256(repr(params).encode() + repr(cfg).encode())
    for src in sorted(Path(__file__).parent.glob("*.py")):
        h.update(src.read_bytes())
    return h.hexdigest()[:20]


def plan_cached(params: RobotParams, cfg: GaitConfig) -> NominalGait:
    """:func:`~bipedrl.gait.nominal.plan`, from the disk cache when the same plan was made."""
    if os.environ.get("BIPEDRL_CACHE", "1") == "0":
        return plan(params, cfg)
    root = Path(os.environ.get("BIPEDRL_CACHE_DIR", Path.home() / ".cache" / "bipedrl"))
    path = root / "gait" / f"{_key(params, cfg)}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as z:
            fields = {f.name: z[f.name] for f in dataclasses.fields(NominalGait) if f.name in z}
        for f in dataclasses.fields(NominalGait):
            if f.name in fields and fields[f.name].ndim == 0 and f.name not in ("support",):
                fields[f.name] = fields[f.name].item()
        return NominalGait(**fields)
    gait = plan(params, cfg)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    arrays = {f.name: np.asarray(getattr(gait, f.name)) for f in dataclasses.fields(NominalGait)}
    np.savez(tmp, **arrays)  # type: ignore[arg-type]
    os.replace(tmp, path)  # atomic: parallel sweep jobs never read a half-written file
    return gait
