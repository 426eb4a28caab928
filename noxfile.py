"""nox sessions: tests, lint, regression, paper (docs/results.md), ray.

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


@nox.session
def paper(session: nox.Session) -> None:
    """Run the experiments behind docs/results.md and the README's figures and table (the
    slope half-step under tracking and hybrid, the walks under three controllers, GARIC
    learning from zero rules, the 105-walk robust_slopes sweep under hybrid, and the runs and
    the sweep again on MuJoCo), report them and write docs/results.md, docs/figures/*.png and
    the README's table (`bipedrl paper`; about 25 min on 2 cores; `nox -s paper -- --keep`
    reuses the parts already finished in runs/paper)."""
    _install(session)
    session.run("bipedrl", "paper", *session.posargs)


@nox.session
def ray(session: nox.Session) -> None:
    """A 4-job sweep through Hydra's Ray launcher on a local Ray instance (not in CI: Ray is
    a large install; run it where Ray installs: ``nox -s ray``)."""
    import tempfile

    _install(session, "ray")
    tmp = tempfile.mkdtemp(prefix="bipedrl_ray_")  # Ray refuses a temp dir inside the venv
    sweep = f"{tmp}/sweep"
    session.run("bipedrl", "run", "-m", "experiment=stand", "duration=0.3", "seed=0,1,2,3",
                "hydra/launcher=ray", "+hydra.launcher.ray.init.num_cpus=2",
                f"hydra.sweep.dir={sweep}", env={"TMPDIR": tmp, "RAY_TMPDIR": tmp})
    session.run("python", "-c", (
        "import pathlib, sys, pandas as pd; "
        f"s = sorted(pathlib.Path('{sweep}').glob('*/summary.csv')); "
        "st = [pd.read_csv(p)['status'][0] for p in s]; print(len(s), st); "
        "sys.exit(0 if len(s) == 4 and set(st) == {'completed'} else 1)"))

