"""The compiled kernels' cache folder is named by what they are compiled from (bipedrl.jit).

Numba alone keys a cached kernel by the stamp of the file that defines it: q_ref's compiled
step inlines helpers from three other files, and an edit of one of them kept loading the old
machine code (seen: a measurement lost to it). The key must move with every file a kernel can
depend on, and stay put for an edit elsewhere."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import bipedrl
from bipedrl.jit import cache_dir, kernel_source_key

PACKAGE = Path(bipedrl.__file__).resolve().parent


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    shutil.copytree(PACKAGE, tmp_path / "bipedrl", ignore=shutil.ignore_patterns("__pycache__"))
    return tmp_path


def _append(path: Path, text: str) -> None:
    path.write_text(path.read_text() + text)


def test_same_sources_same_key(tree: Path) -> None:
    assert kernel_source_key(tree) == kernel_source_key(tree)
    assert kernel_source_key(tree) == kernel_source_key(PACKAGE.parent)  # the path is not in it


@pytest.mark.parametrize("edited", [
    "control/qref/targets.py",   # a helper inlined into q_ref's footholds_step
    "control/qref/kernel.py",    # the kernel's own file
    "robot/joints.py",           # a module a kernel file imports (its constants are frozen)
])
def test_an_edit_a_kernel_depends_on_moves_the_key(tree: Path, edited: str) -> None:
    before = kernel_source_key(tree)
    _append(tree / "bipedrl" / edited, "\n# edited\n")
    assert kernel_source_key(tree) != before


def test_an_edit_elsewhere_keeps_the_key(tree: Path) -> None:
    before = kernel_source_key(tree)
    _append(tree / "bipedrl" / "report" / "figures.py", "\n# edited\n")
    _append(tree / "bipedrl" / "cli.py", "\n# edited\n")
    assert kernel_source_key(tree) == before


def test_cache_dir_follows_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    key = kernel_source_key(PACKAGE.parent)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("BIPEDRL_CACHE_DIR", str(tmp_path))
    assert cache_dir() == tmp_path / "numba" / key
    monkeypatch.setenv("BIPEDRL_CACHE_DIR", "")  # empty: the default, never the current folder
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_dir() == tmp_path / "home" / ".cache" / "bipedrl" / "numba" / key
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "nb"))
    assert cache_dir() == tmp_path / "nb" / f"bipedrl-{key}"


def test_an_unwritable_cache_place_falls_back(tmp_path: Path) -> None:
    """A BIPEDRL_CACHE_DIR that is a file (the gait cache's test of an unusable folder): the
    kernels still load, from a folder that can be written (no import error, no traceback)."""
    import os
    import subprocess
    import sys

    a_file = tmp_path / "not_a_folder"
    a_file.write_text("x")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["BIPEDRL_CACHE_DIR"] = str(a_file)
    code = ("import numba, bipedrl.jit as j; from bipedrl.sim.footpad import pad_forces; "
            "print(numba.config.CACHE_DIR)")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert not r.stdout.strip().startswith(str(a_file))


def test_a_cached_kernel_loads_without_readying_the_compiler() -> None:
    """A kernel loaded from the disk cache is linked in without Numba's context refresh, which
    imports scipy.linalg among every lowering registry (≈ 0.3 s of a run's start, issue 26):
    the loaded kernel computes, scipy.linalg stays out, and a kernel compiled afterwards still
    compiles (the compiler readies the context itself)."""
    import os
    import subprocess
    import sys

    code = ("import sys, numpy as np, numba\n"
            "from bipedrl.model.linalg import cholesky_solve\n"
            "S, b = np.array([[4.0, 1.0], [1.0, 3.0]]), np.array([1.0, 2.0])\n"
            "x = cholesky_solve(S, b)\n"
            "print(sum(cholesky_solve.stats.cache_hits.values()), 'scipy.linalg' in sys.modules,"
            " bool(np.allclose(S @ x, b)))\n"
            "f = numba.njit(lambda a: np.ones(3) * a.sum())\n"
            "print(f(np.arange(3.0)).tolist())\n")
    env = {**os.environ, "PYTHONPATH": str(PACKAGE.parent)}
    for _ in range(2):  # the first may compile into an empty cache; the second loads
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    assert r.stdout.split("\n")[:2] == ["1 False True", "[3.0, 3.0, 3.0]"], r.stdout


def _compiled_then_loaded(tmp_path: Path, code: str) -> list[str]:
    """The output of ``code`` run twice in fresh processes with an empty kernel cache in
    ``tmp_path``: compiled into it, then loaded from it."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(BIPEDRL_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=f"{tmp_path}{os.pathsep}{PACKAGE.parent}")
    outs = []
    for _ in range(2):
        r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        outs.append(r.stdout)
    return outs


def test_a_cached_kernel_that_hashes_gets_the_hash_secret(tmp_path: Path) -> None:
    """The lighter load links a kernel whose machine code names the hash secret (a string's
    hash; its symbols come with ``numba.cpython.hashing``): loaded from the cache, it hashes as
    Python does."""

    (tmp_path / "hashing_kernels.py").write_text(
        "from bipedrl.jit import kernel\n\n\n"
        "@kernel\ndef hashed(s):\n    return hash(s)\n")
    code = ("import hashing_kernels as k\n"
            "print(k.hashed('abc') == hash('abc'), sum(k.hashed.stats.cache_hits.values()))\n")
    outs = [out.strip() for out in _compiled_then_loaded(tmp_path, code)]
    assert outs == ["True 0", "True 1"], outs


def test_a_cached_kernel_calling_blas_loads_cython_blas_alone(tmp_path: Path) -> None:
    """A cached kernel with ``np.dot`` (q_ref's) gets the BLAS module Numba's helpers call,
    scipy.linalg.cython_blas, loaded by itself, without scipy.linalg's package (≈ 0.3 s,
    issue 26): the product is bit for bit the one of the process that compiled it (which
    imported scipy.linalg as Numba does), and scipy.linalg still imports afterwards."""

    (tmp_path / "blas_kernels.py").write_text(
        "import numpy as np\n\nfrom bipedrl.jit import kernel\n\n\n"
        "@kernel\ndef product(a, b):\n    return np.dot(a, b)\n")
    code = ("import sys\nimport numpy as np\nimport blas_kernels as k\n"
            "a = np.sin(np.arange(9.0)).reshape(3, 3); b = np.cos(np.arange(3.0))\n"
            "print([float(x).hex() for x in k.product(a, b)])\n"
            "print('scipy.linalg' in sys.modules, 'scipy.linalg.cython_blas' in sys.modules,"
            " sum(k.product.stats.cache_hits.values()))\n"
            "import scipy.linalg\nfrom scipy.linalg import cython_blas\n"
            "print(cython_blas is sys.modules['scipy.linalg.cython_blas'])\n")
    outs = [out.split("\n")[:3] for out in _compiled_then_loaded(tmp_path, code)]
    assert outs[0][0] == outs[1][0]
    assert outs[0][1] == "True True 0" and outs[1][1:] == ["False True 1", "True"], outs
