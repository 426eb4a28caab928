"""Compiled kernels for the 1 kHz loop (Numba).

The per-step work on the robot's tiny arrays (8 pad corners, a 6×6 base block, one metrics
row) is dozens of numpy calls of about 1 µs each, most of it call overhead. The kernels
marked with :func:`kernel` compile those loops to machine code once (cached on disk, so later
processes load them in milliseconds).

Where the cache lives, and when it is thrown away: Numba keys a cached kernel by the
modification stamp of the one file that defines it, so a helper inlined from another file
(q_ref's ``footholds_step`` inlines ``targets.py``, ``contacts.py`` and ``cop.py``), or a
constant imported from one, could be edited and the old machine code still loaded. Here the
cache is a folder named by a hash of every bipedrl file that defines a kernel and of the
bipedrl modules those import (:func:`kernel_source_key`), with Numba's and Python's versions:
``$BIPEDRL_CACHE_DIR/numba/<key>`` (unset or empty: ``~/.cache/bipedrl/numba/<key>``), or
``$NUMBA_CACHE_DIR/bipedrl-<key>`` where that is set. An edit of any of them compiles
everything once, into a new folder; old folders can be deleted at any time (docs/cache.md).

The kernel is the code. Where a kernel replaced numpy code that documents the same law more
readably, that numpy form lives with the tests (``tests/reference_kernels.py``), which check
that the two agree (``tests/test_kernels.py`` and the module tests); a kernel's docstring
names its reference. ``NUMBA_DISABLE_JIT=1``
runs the kernels as the Python they are written in (for debugging; about 20× slower).
Results are IEEE double: no ``fastmath``, so a seed still fixes every number.
"""

from __future__ import annotations

import hashlib
import logging
import os
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar, cast

F = TypeVar("F", bound=Callable[..., Any])

_KERNELS: list[Any] = []
"""Every dispatcher :func:`kernel` made, in the order their modules were imported."""
COMPILING = ("compiling kernels, once (about 30 s on a fresh clone; cached on disk "
             "for the next runs)…")
"""What the console says when the first kernel of a process is compiled, not loaded."""


class _InLock:
    """Wall seconds spent inside Numba's compiler lock: every compile and every load of a
    cached kernel takes it (a call of a loaded kernel does not). The loop's clock leaves this
    time out (:func:`kernel_seconds`), so ``loop_us_per_step`` is the loop's own cost, not the
    ≈ 25 ms a kernel first called mid-run (P3's at the first touch-down, GARIC's at its first
    tick) takes to load from disk, nor a first run's compiles (issue 26: a single run reported
    970–1300 µs a step where the bench says ≈ 170)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._t0 = 0.0
        self._depth = 0

    def on_start(self, event: Any) -> None:  # noqa: ARG002 - numba's listener interface
        if self._depth == 0:
            self._t0 = time.perf_counter()
        self._depth += 1

    def on_end(self, event: Any) -> None:  # noqa: ARG002
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._t0


class _FirstCompile(_InLock):
    """Numba's ``numba:compile`` event fires only when a kernel is compiled (a cache miss), not
    when it is loaded from disk: the first one says so on the console (issue 26: a first run
    sat silent for 30 s); the total is logged at the end of the run (:func:`compile_seconds`)."""

    def __init__(self) -> None:
        super().__init__()
        self.said = False
        self.count = 0

    def on_start(self, event: Any) -> None:
        if not self.said:
            self.said = True
            logging.getLogger("bipedrl").info(COMPILING)
        super().on_start(event)

    def on_end(self, event: Any) -> None:
        super().on_end(event)
        if self._depth == 0:
            self.count += 1


_FIRST: _FirstCompile | None = None
_LOCK = _InLock()


def _listen() -> None:
    global _FIRST
    if _FIRST is None:
        from numba.core import event

        _FIRST = _FirstCompile()
        for kind, obj in (("numba:compile", _FIRST), ("numba:compiler_lock", _LOCK)):
            listener = type("Listener", (event.Listener,), {
                "on_start": lambda self, ev, o=obj: o.on_start(ev),
                "on_end": lambda self, ev, o=obj: o.on_end(ev)})()
            event.register(kind, listener)


def kernel_seconds() -> float:
    """Wall seconds this process has spent compiling kernels or loading them from the disk
    cache so far (:class:`_InLock`)."""
    return _LOCK.seconds


def compile_seconds() -> tuple[int, float]:
    """(kernels compiled, wall seconds spent compiling them) in this process so far (a kernel
    compiled inside another's compile, e.g. an inlined helper, counts with it)."""
    return (0, 0.0) if _FIRST is None else (_FIRST.count, _FIRST.seconds)


_KERNEL_MARK = re.compile(r"^@(?:inline_|leaf_)?kernel\b", re.M)
_IMPORT = re.compile(r"^\s*(?:from|import)\s+(bipedrl(?:\.\w+)*)", re.M)


def kernel_source_key(root: Path) -> str:
    """16 hex digits of SHA-256 over the package under ``root`` (the folder of ``bipedrl``):
    every file that defines a kernel (a line ``@kernel``, ``@leaf_kernel`` or
    ``@inline_kernel``), every
    bipedrl module such a file imports, their paths and bytes, and the Numba and Python
    versions. What a compiled kernel can depend on is in it; an edit anywhere else (a report,
    the CLI) leaves the key, and the cache, as they are."""
    import numba

    text = {f.relative_to(root).as_posix(): f.read_bytes()
            for f in (root / "bipedrl").rglob("*.py")}
    files = {f for f, b in text.items()
             if b"@kernel" in b or b"@inline_kernel" in b or b"@leaf_kernel" in b}
    files = {f for f in files if _KERNEL_MARK.search(text[f].decode())}
    for f in list(files):
        for name in _IMPORT.findall(text[f].decode()):
            stem = name.replace(".", "/")
            files.update(c for c in (f"{stem}.py", f"{stem}/__init__.py") if c in text)
    h = hashlib.sha256(f"numba {numba.__version__}; python {sys.version}".encode())
    for f in sorted(files):
        h.update(f.encode() + b"\0" + text[f] + b"\0")
    return h.hexdigest()[:16]


def _home_cache() -> Path:
    return Path.home() / ".cache" / "bipedrl"


def cache_root() -> Path:
    """``$BIPEDRL_CACHE_DIR`` (unset or empty: ``~/.cache/bipedrl``): the folder of bipedrl's
    caches, the compiled kernels' (``numba/``) and the planned gaits' (``gait/``)."""
    return Path(os.environ.get("BIPEDRL_CACHE_DIR") or _home_cache()).expanduser()


def cache_dir(key: str | None = None) -> Path:
    """The folder of this checkout's compiled kernels (module docstring); ``key``: its
    :func:`kernel_source_key`, when the caller has it already."""
    key = key or kernel_source_key(Path(__file__).resolve().parents[1])
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        return Path(numba_dir).expanduser() / f"bipedrl-{key}"
    return cache_root() / "numba" / key


def _writable(d: Path) -> bool:
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def _use_cache_dir() -> None:
    """Point Numba's cache at :func:`cache_dir` before the first kernel is made (Numba picks
    a kernel's cache folder when it is decorated). A folder that cannot be written (a
    ``BIPEDRL_CACHE_DIR`` on a read-only place, a file) falls back to the default under the
    home folder, and failing that to Numba's own place; the gait cache says what is wrong
    with the folder (docs/cache.md)."""
    global _CACHE_SET
    if not _CACHE_SET:
        import numba

        _CACHE_SET = True
        key = kernel_source_key(Path(__file__).resolve().parents[1])
        for d in (cache_dir(key), _home_cache() / "numba" / key):
            if _writable(d):
                numba.config.CACHE_DIR = str(d)  # type: ignore[attr-defined]
                return


_CACHE_SET = False


_LOADER: Any = None


def _loading_cache(py_func: Callable[..., Any]) -> Any:
    """Numba's disk cache of ``py_func`` that loads a cached kernel without first readying the
    compiler (issue 26: start-up).

    Numba's ``FunctionCache.load_overload`` refreshes the target context before it loads:
    it imports and installs every lowering registry (``numba.np.arraymath`` imports
    ``scipy.linalg`` to see whether BLAS is there), ≈ 0.3 s of CPU, ≈ 0.2 s of it scipy's
    import, although a cached kernel is machine code that is only linked in. What loading
    needs is done here instead: the runtime (NRT) initialised, and ``numba.np.arrayobj``
    imported (below; with it ``numba.cpython.hashing``, which puts the hash secret's symbols
    in LLVM's table, for a kernel that hashes). A kernel that is not in the cache is compiled
    as before: Numba's compiler
    refreshes the context itself (``CompilerBase.__init__``). The loaded machine code is the
    same, so are the numbers. A kernel that calls BLAS (q_ref's ``np.dot``) gets
    ``scipy.linalg.cython_blas`` loaded by itself (:func:`_load_cython_blas`).

    ``numba.np.arrayobj`` (≈ 70 ms of CPU with what it imports) is imported at the first load:
    the environment of a kernel that makes an array (nearly every one) imports it when it is
    unpickled, and where that first happened in the loop (the model's kernel), the recorder's
    child, forked before, imported it once more for its own kernels. Imported at the first
    load (the pads' preload), it is the child's by the fork. (It imports
    ``numba.cpython.hashing``, so importing that only for a kernel whose machine code names
    the hash secret, tried, saved nothing.)"""
    global _LOADER
    if _LOADER is None:
        from numba.core.caching import CompileResultCacheImpl, FunctionCache
        from numba.core.runtime import rtsys

        class KernelImpl(CompileResultCacheImpl):
            def rebuild(self, target_context: Any, payload: Any) -> Any:
                _, kind, data = payload[0]  # the library: name, "object", (object code, bitcode)
                code = data[0] if kind == "object" else data
                if any(f in code for f in _BLAS_HELPERS):
                    _load_cython_blas()
                return super().rebuild(target_context, payload)

        class KernelCache(FunctionCache):
            _impl_class = KernelImpl

            def load_overload(self, sig: Any, target_context: Any) -> Any:
                rtsys.initialize(target_context)
                import numba.np.arrayobj  # noqa: F401 - at the first load: see above
                with self._guard_against_spurious_io_errors():
                    return self._load_overload(sig, target_context)

        _LOADER = KernelCache
    return _LOADER(py_func)


_BLAS_HELPERS = (b"numba_xxgemm", b"numba_xxgemv", b"numba_xxdot")
"""Numba's C helpers of ``np.dot`` and ``@``: they take BLAS from ``scipy.linalg.cython_blas``."""
_CYTHON_BLAS = "scipy.linalg.cython_blas"


def _load_cython_blas() -> None:
    """Load ``scipy.linalg.cython_blas``, the extension module whose BLAS Numba's ``np.dot``
    calls (its helpers import it by name at their first call), by itself: ≈ 3 ms, where the
    import through its package runs ``scipy.linalg``'s ``__init__`` (all of scipy.linalg,
    scipy's array-API layer, numpy.f2py: ≈ 0.3 s of CPU, issue 26: start-up). The same file,
    so the same BLAS and the same numbers. Nothing is done where ``scipy.linalg`` is already
    imported or the file is not found (the helpers then import it as before). A later
    ``import scipy.linalg`` runs as usual and ``from scipy.linalg import cython_blas`` finds
    this module; only the attribute ``scipy.linalg.cython_blas`` is not set on the package."""
    if _CYTHON_BLAS in sys.modules or "scipy.linalg" in sys.modules:
        return
    import importlib.machinery as machinery
    import importlib.util

    import scipy

    folder = Path(scipy.__file__).resolve().parent / "linalg"
    finder = machinery.FileFinder(str(folder), (machinery.ExtensionFileLoader,
                                                machinery.EXTENSION_SUFFIXES))
    spec = finder.find_spec(_CYTHON_BLAS)
    if spec is None or spec.loader is None:
        return
    module = importlib.util.module_from_spec(spec)
    sys.modules[_CYTHON_BLAS] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[_CYTHON_BLAS]
        raise


def kernel(fn: F) -> F:
    """``numba.njit(cache=True)``: compiled on first call, cached on disk (:func:`cache_dir`),
    loaded from there without readying Numba's compiler (:func:`_loading_cache`)."""
    import numba

    _use_cache_dir()
    _listen()
    d = numba.njit(cache=True, nogil=True)(fn)
    # njit(cache=True) set Numba's FunctionCache; the same cache, loading lighter:
    d._cache = _loading_cache(d.py_func)  # type: ignore[attr-defined]
    _KERNELS.append(d)
    return cast(F, d)


def leaf_kernel(fn: F) -> F:
    """:func:`kernel` without Numba's runtime (NRT), for a kernel that allocates no array and
    calls no other kernel (it reads and writes the arrays it is given): each array argument
    is then passed as it is, where with the runtime Numba allocates a MemInfo for it and
    releases it after the call (≈ 40 ns an array; the metrics row's kernel takes 15). The same
    machine code for the arithmetic, so the same numbers. A leaf kernel that made an array
    would not compile."""
    import numba

    _use_cache_dir()
    _listen()
    no_runtime: dict[str, Any] = {"_nrt": False}  # (Numba's flag: not in its type stubs)
    d = numba.njit(cache=True, nogil=True, **no_runtime)(fn)
    d._cache = _loading_cache(d.py_func)  # type: ignore[attr-defined]
    _KERNELS.append(d)
    return cast(F, d)


def inline_kernel(fn: F) -> F:
    """A helper of kernels, inlined into its callers by Numba (``inline="always"``): a
    call that passes arrays costs their reference counting, ≈ 25 ns, where the helper
    itself takes a few (the recorder's number formatting, called 167 times a row)."""
    import numba

    _use_cache_dir()
    _listen()
    return cast(F, numba.njit(cache=True, nogil=True, inline="always")(fn))


__all__ = ["cache_dir", "cache_root", "compile_seconds", "inline_kernel", "kernel",
           "kernel_seconds", "kernel_source_key", "leaf_kernel"]
