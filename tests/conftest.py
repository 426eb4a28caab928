"""Test-session settings.

The compiled kernels' cache (bipedrl.jit.cache_dir) follows ``HOME`` and ``BIPEDRL_CACHE_DIR``,
which some tests point at temporary folders for the gait cache; a subprocess of such a test
would compile every kernel again (≈ 30 s). One ``NUMBA_CACHE_DIR`` for the session, inherited
by every subprocess, keeps one compile per session."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("NUMBA_CACHE_DIR", str(Path.home() / ".cache" / "bipedrl" / "numba-tests"))
