"""A nominal gait as a file: every :class:`~bipedrl.gait.nominal.NominalGait` array in one npz.

``nominal.npz`` in a run folder (``experiment=nominal``) lets ``bipedrl report`` draw Fig. 6 / 7
from the folder alone; the gait cache (:mod:`bipedrl.experiment.gaitcache`) stores plans the
same way. No pickles: the file loads with ``allow_pickle=False``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from bipedrl.gait.nominal import NominalGait


def save_gait(gait: NominalGait, path: str | Path, compress: bool = True,
              extra: dict[str, str] | None = None) -> Path:
    """Every field of ``gait`` (and the strings ``extra``) into ``path`` (npz), written
    atomically (a temporary file renamed into place: parallel sweep jobs never read half a
    file; a failed write leaves no temporary file)."""
    path = Path(path)
    arrays: dict[str, Any] = {f.name: np.asarray(getattr(gait, f.name))
                              for f in dataclasses.fields(NominalGait)}
    arrays.update({k: np.asarray(v) for k, v in (extra or {}).items()})
    tmp = path.with_name(path.stem + f".tmp{os.getpid()}.npz")
    try:
        (np.savez_compressed if compress else np.savez)(tmp, **arrays)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return path


def load_gait(path: str | Path) -> NominalGait:
    """Inverse of :func:`save_gait`."""
    with np.load(path, allow_pickle=False) as z:
        fields = {f.name: z[f.name] for f in dataclasses.fields(NominalGait) if f.name in z}
    for k, v in fields.items():
        if v.ndim == 0:
            fields[k] = v.item()
    return NominalGait(**fields)
