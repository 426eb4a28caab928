"""A run folder's saved Hydra files (``.hydra/config.yaml``, ``.hydra/overrides.yaml``), each
parsed once per report process.

A sweep's report asks for them per job from several tables (the dt of the metrics check, the
slope, push and model tables, every table's variant label); OmegaConf parses a run's config
in ≈ 40 ms, so parsing it once instead of five to ten times is most of what a 105-job report
costs beyond its figures (issue 26). Keyed by path, modification time and size: a file
rewritten between two reports is read again. Callers must not modify what they get.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any


@functools.lru_cache(maxsize=4096)
def _load(path: str, mtime_ns: int, size: int) -> Any:  # noqa: ARG001 - the cache key
    from omegaconf import OmegaConf

    return OmegaConf.load(path)


def load(path: Path) -> Any:
    """``OmegaConf.load(path)``, cached; raises as it does (e.g. FileNotFoundError)."""
    st = os.stat(path)
    return _load(str(path), st.st_mtime_ns, st.st_size)


def config(folder: Path) -> Any:
    """The run's resolved config as saved by Hydra."""
    return load(folder / ".hydra" / "config.yaml")


def overrides(folder: Path) -> Any:
    """The run's command-line overrides as saved by Hydra (a list)."""
    return load(folder / ".hydra" / "overrides.yaml")
