"""nox sessions: tests, lint, regression.

Each session installs a CPU build of torch first (an unpinned torch pulls a CUDA build
of several GB), then the project.
"""

from __future__ import annotations

import nox

nox.options.sessions = ["tests", "lint"]
nox.options.reuse_existing_virtualenvs = True
TORCH = "torch==2.13.0"


def _install(session: nox.Session, extra: str = "dev") -> None:
    session.install(TORCH)
    session.install("-e", f".[{extra}]")


@nox.session
def tests(session: nox.Session) -> None:
    """pytest: physics, learning and runner invariants."""
    _install(session)
    session.run("pytest", *session.posargs)


@nox.session
def lint(session: nox.Session) -> None:
    """ruff (style, imports, bugbear), mypy (types) and import-linter (the architecture
    contracts in pyproject.toml: pybullet only in bipedrl.sim, no import circle, ...)."""
    _install(session)
    session.run("ruff", "check", "bipedrl", "tests", "noxfile.py")
    session.run("mypy")
    session.run("lint-imports")


@nox.session
def regression(session: nox.Session) -> None:
    """Run every experiment in conf/experiment with fixed seeds; compare summary.csv with
    tests/regression/baseline.csv (tolerances in tests/regression/compare.py)."""
    _install(session)
    session.run("python", "tests/regression/compare.py", *session.posargs)
