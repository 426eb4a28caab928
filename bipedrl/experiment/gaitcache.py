"""Plans are deterministic and take seconds to minutes: keep them on disk, keyed by what
determines them.

Where: ``$BIPEDRL_CACHE_DIR/gait/<key>.npz`` (``BIPEDRL_CACHE_DIR`` unset or empty:
``~/.cache/bipedrl``); ``BIPEDRL_CACHE=0`` disables the cache (docs/cache.md).

The key hashes the robot parameters, the gait config, the source of every bipedrl module the
planner imports (found by following the imports of :mod:`bipedrl.gait.nominal`, not a hand
list), the version of every other package those modules import (numpy, pinocchio, ...) and
Python's, so a change of any of them replans.

An entry holds its key and a SHA-256 of its arrays: a file that does not load, lacks a field,
fails the checksum or holds another key (damaged by a kill or a full disk, or copied in) is
named in one warning, replanned and replaced. A cache folder that cannot be read or written
gives one warning and the run goes on without the cache.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import logging
import os
import sys
from pathlib import Path

import numpy as np

from bipedrl.gait.config import GaitConfig
from bipedrl.gait.nominal import NominalGait, plan
from bipedrl.jit import cache_root
from bipedrl.recording.gaitfile import load_gait, save_gait
from bipedrl.robot.params import RobotParams

log = logging.getLogger("bipedrl")
_PKG = Path(__file__).resolve().parent.parent
PLANNER = "bipedrl.gait.nominal"
FORMAT = "1"
"""The entry's layout (key + checksum fields); part of the key."""


def _module_file(name: str) -> Path | None:
    rel = Path(*name.split(".")[1:])
    for p in (_PKG / rel / "__init__.py", (_PKG / rel).with_suffix(".py")):
        if p.is_file():
            return p
    return None


def _imports(path: Path, name: str) -> set[str]:
    """Absolute names of the modules ``path`` (module ``name``) imports, at any depth of its
    code (a function-level import counts: the planner may run it)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)  # a submodule imported by name
    return out


@functools.cache
def planner_sources() -> tuple[tuple[Path, ...], tuple[str, ...]]:
    """(the bipedrl source files the planner depends on, the other top-level packages they
    import), following imports from :data:`PLANNER` and through each package's ``__init__``."""
    files: dict[str, Path] = {}
    external: set[str] = set()
    todo = [PLANNER]
    while todo:
        name = todo.pop()
        if name in files:
            continue
        top = name.split(".")[0]
        if top != "bipedrl":
            if top not in sys.stdlib_module_names and top != "__future__":
                external.add(top)
            continue
        path = _module_file(name)
        if path is None:  # a name imported from a module, not a module
            continue
        files[name] = path
        parent = name.rpartition(".")[0]
        if parent:
            todo.append(parent)  # importing a.b runs a/__init__.py first
        todo += sorted(_imports(path, name))
    return tuple(sorted(files.values())), tuple(sorted(external))


def _version(top: str) -> str:
    """``dist==version`` of the distribution(s) that install the top-level module ``top``.

    The distribution of the module's own name first (numpy, numba: one metadata read), else
    the module's ``__version__`` (pinocchio, which ``pin`` installs in a layout no distribution
    lists), else the scan of every installed distribution (``packages_distributions``, ≈ 0.5 s
    with this project's dependencies: it was a third of a short run's start-up, once per
    module). For this project's modules the same strings as the scan gave."""
    from importlib import metadata

    try:
        dist = metadata.distribution(top)
        if top in _top_levels(dist):
            return f"{dist.metadata['Name']}=={dist.version}"
    except metadata.PackageNotFoundError:
        pass
    own = getattr(sys.modules.get(top), "__version__", None)
    if isinstance(own, str):
        return f"{top}=={own}"
    dists = _all_distributions().get(top, [])
    versions = []
    for d in sorted(set(dists)):
        try:
            versions.append(f"{d}=={metadata.version(d)}")
        except metadata.PackageNotFoundError:
            pass
    if not versions:
        mod = sys.modules.get(top)
        versions.append(f"{top}=={getattr(mod, '__version__', '?')}")
    return ",".join(versions)


def _top_levels(dist) -> set[str]:
    """The top-level modules a distribution installs (top_level.txt, else its file list)."""
    text = dist.read_text("top_level.txt")
    if text:
        return set(text.split())
    return {f.parts[0].removesuffix(".py") for f in (dist.files or []) if f.parts}


@functools.cache
def _all_distributions() -> dict[str, list[str]]:
    from importlib import metadata

    return dict(metadata.packages_distributions())


@functools.cache
def _code_digest() -> bytes:
    files, external = planner_sources()
    h = hashlib.sha256(f"format {FORMAT}; python {sys.version_info[:3]}\n".encode())
    for src in files:
        h.update(str(src.relative_to(_PKG)).encode() + b"\0" + src.read_bytes())
    for top in external:
        h.update(_version(top).encode() + b"\n")
    return h.digest()


def cache_key(params: RobotParams, cfg: GaitConfig) -> str:
    h = hashlib.sha256(repr(params).encode() + repr(cfg).encode())
    h.update(_code_digest())
    return h.hexdigest()[:20]


def cache_dir() -> Path | None:
    """The gait cache folder, or None when ``BIPEDRL_CACHE=0``."""
    if os.environ.get("BIPEDRL_CACHE", "1") == "0":
        return None
    return cache_root() / "gait"


def gait_digest(gait: NominalGait) -> str:
    """SHA-256 of every field of ``gait`` (name, dtype, shape and bytes, in field order)."""
    h = hashlib.sha256()
    for f in dataclasses.fields(NominalGait):
        a = np.ascontiguousarray(np.asarray(getattr(gait, f.name)))
        h.update(f"{f.name}:{a.dtype.str}:{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


class DamagedEntry(Exception):
    pass


def load_entry(path: Path, key: str) -> NominalGait:
    """The gait of the cache entry ``path``; :class:`DamagedEntry` (the reason) when it does
    not load, lacks a field, holds another key or fails its checksum."""
    try:
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            stored_key = str(z["cache_key"]) if "cache_key" in names else None
            stored_sum = str(z["sha256"]) if "sha256" in names else None
        gait = load_gait(path)
    except Exception as e:  # BadZipFile, a pickled array (ValueError), a missing field, ...
        raise DamagedEntry(f"does not load: {type(e).__name__}: {e}") from None
    if stored_key != key or stored_sum is None:
        raise DamagedEntry("not an entry of this key (a foreign or old file)")
    if gait_digest(gait) != stored_sum:
        raise DamagedEntry("checksum mismatch")
    return gait


def _plan(params: RobotParams, cfg: GaitConfig) -> NominalGait:
    """:func:`plan` with its full-body passes as a progress bar on a terminal (a 100-step walk
    plans for more than a minute)."""
    from bipedrl.progress import bar, on_terminal

    if not on_terminal():
        return plan(params, cfg)
    steps = f"{cfg.n_steps}-step walk" if cfg.kind == "walk" else cfg.kind
    with bar(total=cfg.refine_iterations + 1, desc=f"planning the gait ({steps})",
             unit="pass") as b:
        return plan(params, cfg, progress=lambda done, total: b.update(done - b.n))


def plan_cached(params: RobotParams, cfg: GaitConfig) -> NominalGait:
    """:func:`~bipedrl.gait.nominal.plan`, from the disk cache when the same plan was made."""
    folder = cache_dir()
    if folder is None:
        return _plan(params, cfg)
    key = cache_key(params, cfg)
    path = folder / f"{key}.npz"
    try:
        present = path.is_file()
    except OSError as e:
        log.warning("gait cache: %s cannot be read (%s); running without the cache", folder,
                    e.strerror or e)
        return _plan(params, cfg)
    if present:
        try:
            return load_entry(path, key)
        except DamagedEntry as e:
            log.warning("gait cache: %s is damaged (%s); replanning and replacing it", path,
                        str(e).splitlines()[0] if str(e) else "")
    gait = _plan(params, cfg)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        save_gait(gait, path, compress=False, extra={"cache_key": key,
                                                     "sha256": gait_digest(gait)})
    except OSError as e:
        log.warning("gait cache: %s cannot be written (%s); running without the cache",
                    folder, e.strerror or e)
    return gait
