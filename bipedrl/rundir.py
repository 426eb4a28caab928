"""Where a run writes: one folder per run, never shared, never reused by accident.

``bipedrl run`` resolves the output folder before Hydra runs (``hydra.run.dir`` for a run,
``hydra.sweep.dir`` for a sweep, from ``conf/config.yaml`` or the command line) and claims
it here, then hands Hydra the claimed path explicitly:

* the default, time-stamped folder (``runs/<experiment>/<date>_<time>``) gets a suffix
  ``_2``, ``_3`` ... when another run took that name in the same second;
* a folder the user names must be new or empty; one that holds anything is refused, with one
  line, unless ``--overwrite`` is given — and then only if it is a bipedrl output folder
  (``.hydra/``, ``summary.csv``, ``multirun.yaml`` or ``bipedrl.log`` in it): it is moved
  aside and deleted, so no old report.md, figures/, policy.pt or log is left behind;
* a folder that cannot be created (``/proc/nope``, a path under a file, no permission) is
  refused with one line naming the key, the path and the cause.

Claiming is atomic, so two runs started together never share a folder: a run folder is
claimed by creating its ``.hydra/`` (which Hydra then fills), a sweep folder by creating its
``multirun.yaml`` (which Hydra then writes) — each with an exclusive create that only one
process can win.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

MARKERS = (".hydra", "summary.csv", "multirun.yaml", "bipedrl.log")
"""Entries that make a folder a bipedrl output folder (one --overwrite may delete)."""


class RunDirError(ValueError):
    """The output folder cannot be used; the message is one line naming the key."""


def _cause(e: OSError) -> str:
    return e.strerror or type(e).__name__


def _claim_marker(folder: Path, sweep: bool) -> bool:
    """Exclusively create the marker of ``folder``; False when another run holds it."""
    try:
        if sweep:
            os.close(os.open(folder / "multirun.yaml", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        else:
            os.mkdir(folder / ".hydra")
        return True
    except FileExistsError:
        return False


def _try_claim(folder: Path, sweep: bool) -> bool:
    """Claim ``folder`` if it is new or empty; False if it is taken (not empty)."""
    try:
        os.mkdir(folder)
    except FileExistsError:
        if not folder.is_dir() or any(folder.iterdir()):
            return False
    return _claim_marker(folder, sweep)


def _make_parent(key: str, folder: Path) -> None:
    for up in folder.absolute().parents:  # "a path under a file": say which file
        if up.exists():
            if not up.is_dir():
                raise RunDirError(f"{key}={folder}: cannot create the folder: {up} is a file")
            break
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RunDirError(f"{key}={folder}: cannot create the folder: {_cause(e)}") from None
    if not os.access(folder.parent, os.W_OK | os.X_OK):
        raise RunDirError(f"{key}={folder}: cannot create the folder: {folder.parent} is not "
                          "writable")


def claim_default(key: str, folder: Path, sweep: bool = False) -> Path:
    """Claim the time-stamped default ``folder``, or ``folder_2``, ``folder_3`` ... if taken."""
    _make_parent(key, folder)
    for n in range(1, 1000):
        cand = folder if n == 1 else folder.with_name(f"{folder.name}_{n}")
        try:
            if _try_claim(cand, sweep):
                return cand
        except OSError as e:
            raise RunDirError(f"{key}={cand}: cannot create the folder: {_cause(e)}") from None
    raise RunDirError(f"{key}={folder}: 999 folders of that name exist already")


def claim_named(key: str, folder: Path, sweep: bool = False, overwrite: bool = False) -> Path:
    """Claim the folder the user named: new or empty, or (``overwrite``) a bipedrl output
    folder, which is then deleted first."""
    if folder.exists() and not folder.is_dir():
        raise RunDirError(f"{key}={folder}: exists and is not a folder")
    _make_parent(key, folder)
    try:
        if _try_claim(folder, sweep):
            return folder
        if not overwrite:
            n = sum(1 for _ in folder.iterdir())
            raise RunDirError(f"{key}={folder}: the folder exists and is not empty ({n} "
                              "entries); name another, or pass --overwrite to replace it")
        if not any((folder / m).exists() for m in MARKERS):
            raise RunDirError(f"{key}={folder}: not a bipedrl output folder (none of "
                              f"{', '.join(MARKERS)}); --overwrite deletes only those")
        old = folder.with_name(f".{folder.name}.replaced-{os.getpid()}")
        os.rename(folder, old)  # atomic: a concurrent run sees either the old or no folder
        try:
            if not _try_claim(folder, sweep):
                raise RunDirError(f"{key}={folder}: another run claimed the folder meanwhile")
        finally:
            shutil.rmtree(old, ignore_errors=True)
        return folder
    except OSError as e:
        raise RunDirError(f"{key}={folder}: cannot use the folder: {_cause(e)}") from None


def claim_output(argv: list[str], base: list[str], multirun: bool, overwrite: bool,
                 config_dir: Path, composed: Any = None) -> tuple[list[str], Path]:
    """Resolve and claim the output folder of ``bipedrl run argv`` (``base``: the task
    overrides, first value of each sweep); returns the arguments for Hydra, with the claimed
    folder as an explicit ``hydra.run.dir`` / ``hydra.sweep.dir``, and the folder.
    ``composed``: that config, already composed with its ``hydra`` node (not composed again)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    key = "hydra.sweep.dir" if multirun else "hydra.run.dir"

    def key_of(a: str) -> str:
        return a.split("=", 1)[0].lstrip("+~")

    hydra_args = [a for a in argv if "=" in a and not a.startswith("-")  # with the groups they
                  and key_of(a).startswith(("hydra.", "hydra/"))]  # need (hydra/launcher=…)
    GlobalHydra.instance().clear()
    try:
        if composed is not None:
            folder = Path(str(OmegaConf.select(composed, key)))
        else:
            with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
                cfg = compose(config_name="config", overrides=[*base, *hydra_args],
                              return_hydra_config=True)
                folder = Path(str(OmegaConf.select(cfg, key)))
    except Exception as e:
        raise RunDirError(f"{key}: cannot resolve the output folder: "
                          f"{str(e).splitlines()[0] if str(e) else type(e).__name__}") from None
    finally:
        GlobalHydra.instance().clear()
    named = any(key_of(a) == key for a in hydra_args)
    claimed = (claim_named(key, folder, multirun, overwrite) if named
               else claim_default(key, folder, multirun))
    rest = [a for a in argv if not ("=" in a and key_of(a) == key)]
    # right after the last override: Hydra's overrides are one run of positional arguments,
    # and one put after a flag's value (``--config-name config``) would not be read
    at = max((i + 1 for i, a in enumerate(rest) if "=" in a and not a.startswith("-")),
             default=len(rest))
    return [*rest[:at], f"{key}={quote(claimed)}", *rest[at:]], claimed


def quote(path: Path | str) -> str:
    """``path`` as a quoted Hydra override value (commas, spaces, ``=`` stay literal)."""
    text = str(path).replace("\\", "\\\\").replace("'", "\\'")
    return f"'{text}'"


def failed_jobs(folder: Path, sweep: bool) -> list[str]:
    """The runs in ``folder`` (a run folder, or a sweep's job folders) whose summary.csv is
    missing or says ``error``: ``<name> (<why>)`` each."""
    import pandas as pd

    jobs = sorted(p for p in folder.iterdir() if (p / ".hydra").is_dir()) if sweep else [folder]
    bad = []
    for job in jobs:
        try:
            status = str(pd.read_csv(job / "summary.csv")["status"].iloc[0])
        except FileNotFoundError:
            status = "no summary.csv"
        except Exception as e:  # an unreadable summary is a failed job too
            status = f"unreadable summary.csv: {type(e).__name__}"
        if status not in ("completed", "fell", "interrupted", "diverged"):
            bad.append(f"{job.name} ({status})")
    return bad
