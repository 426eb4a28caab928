"""What ``bipedrl report`` may draw from a run folder, and what it must warn about.

Before a figure is drawn, every input is checked and the folder is presented to the figure
code as a *staging view*: a hidden folder beside ``figures/`` that links the run's files,
except where one is damaged:

* ``metrics.csv`` cut mid-row (a run killed while writing): the view holds a copy with the
  whole rows only, and report.md says so; when it ends before the time summary.csv reports,
  report.md says that the tables are the run's and the figures what was recorded;
* ``log.mcap`` that cannot be decoded (not just cut short: that the reader tolerates): left
  out of the view (no stick figure from ``/tf``), with a warning;
* ``metrics.csv`` missing or empty (a run that failed before its first step): no figures,
  with a warning;
* ``summary.csv`` missing or unreadable in a run folder: :class:`ReportError` (one line).

The figures are drawn into the view's ``figures/``; only when everything is drawn does it
replace the run's ``figures/`` (a rename), so a report that fails half-way leaves the old
figures and report.md as they were, never half a folder.
"""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from bipedrl.recording.reader import is_finished

log = logging.getLogger("bipedrl")
FINISHED = ("completed",)
"""Statuses averaged in "Comparison over seeds"; every other run is listed on its own."""

STAGING_PREFIX = ".report-staging-"


class ReportError(ValueError):
    """The folder cannot be reported; the message is one line naming the file."""


def _first_line(e: BaseException) -> str:
    text = str(e).strip().splitlines()
    return f"{type(e).__name__}: {text[0]}" if text else type(e).__name__


@dataclass
class RunInput:
    """One run folder as the report sees it."""

    folder: Path
    summary: pd.Series | None = None
    problem: str | None = None  # why it cannot be tabled (no or unreadable summary.csv)
    warnings: list[str] = field(default_factory=list)
    metrics_ok: bool = False  # has metrics rows to draw
    cleaned_metrics: bytes | None = None  # whole rows of a metrics.csv cut mid-row
    mcap_ok: bool = True

    @property
    def status(self) -> str:
        if self.summary is None:
            return "missing"
        return str(self.summary.get("status", "missing"))


def read_summary(folder: Path) -> pd.Series:
    """The summary row of ``folder``; ReportError (one line) when missing or unreadable."""
    path = folder / "summary.csv"
    try:
        df = pd.read_csv(path)
    except FileNotFoundError:
        raise ReportError(f"{path}: no such file (the run did not finish its summary)") from None
    except Exception as e:
        raise ReportError(f"{path}: unreadable ({_first_line(e)})") from None
    if len(df) != 1 or "status" not in df.columns:
        raise ReportError(f"{path}: expected one row with a status column, got {len(df)} rows")
    return df.iloc[0]


def _dt(folder: Path) -> float:
    from omegaconf import OmegaConf

    from bipedrl.report import saved

    with contextlib.suppress(Exception):
        return float(OmegaConf.select(saved.config(folder), "dt", default=0.001))
    return 0.001


def _check_metrics(run: RunInput) -> None:
    path = run.folder / "metrics.csv"
    if not path.is_file():
        run.warnings.append(f"`metrics.csv` is missing (status {run.status}): no figures")
        return
    raw = path.read_bytes()
    if not raw.endswith(b"\n"):
        cut = raw.rfind(b"\n") + 1
        raw = raw[:cut]
        run.cleaned_metrics = raw
        run.warnings.append("`metrics.csv` ends mid-row (the run was cut while writing): the "
                            "figures use its whole rows only")
    try:
        from io import BytesIO

        m = pd.read_csv(BytesIO(raw), usecols=["t", "episode"])
    except Exception as e:
        run.warnings.append(f"`metrics.csv` is unreadable ({_first_line(e)}): no figures")
        return
    if m.empty:
        run.warnings.append(f"`metrics.csv` has no rows (status {run.status}): no figures")
        return
    run.metrics_ok = True
    if run.summary is not None:
        dt = _dt(run.folder)
        last = m[m["episode"] == m["episode"].max()]
        recorded = float(last["t"].iloc[-1]) + dt
        try:
            claimed = float(run.summary.get("duration_s"))  # type: ignore[arg-type]
        except (TypeError, ValueError):
            claimed = float("nan")
        if pd.notna(claimed) and abs(recorded - claimed) > 1.5 * dt:
            run.warnings.append(f"`metrics.csv` ends at t = {recorded:.3f} s but summary.csv "
                                f"says duration_s = {claimed:.3f} s: the tables give the "
                                "run's numbers, the figures what was recorded")


def _check_mcap(run: RunInput) -> None:
    """Decode every record of log.mcap, each chunk checked against its CRC (a zstd frame
    with damaged data may still decode); a file cut short (no footer) is fine, a corrupt one
    is left out of the view."""
    path = run.folder / "log.mcap"
    if not path.is_file():
        return
    from mcap.exceptions import McapError
    from mcap.stream_reader import StreamReader

    try:
        with open(path, "rb") as f:
            for _ in StreamReader(f, skip_magic=False, validate_crcs=True).records:
                pass
    except (McapError, EOFError) as e:
        if not is_finished(path):  # cut short: the reader keeps the complete chunks
            run.warnings.append("`log.mcap` has no footer (the run was killed): figures from "
                                "its complete chunks")
            return
        run.mcap_ok = False
        run.warnings.append(f"`log.mcap` is unreadable ({_first_line(e)}): left out (no stick "
                            "figure from /tf)")
    except Exception as e:
        run.mcap_ok = False
        run.warnings.append(f"`log.mcap` is unreadable ({_first_line(e)}): left out (no stick "
                            "figure from /tf)")


def _check_metrics_end(run: RunInput) -> None:
    """:func:`_check_metrics` from the file's header and last row alone (a large sweep's
    aggregates read only summary.csv; parsing every job's metrics.csv would cost ≈ 0.3 s a
    job): missing, empty, cut mid-row and ending early are told apart the same way."""
    path = run.folder / "metrics.csv"
    if not path.is_file() or path.stat().st_size == 0:
        run.warnings.append(f"`metrics.csv` is missing (status {run.status}): no figures")
        return
    with open(path, "rb") as f:
        header = f.readline().decode(errors="replace").rstrip("\n").split(",")
        size = f.seek(0, os.SEEK_END)
        f.seek(max(0, size - 65536))
        tail = f.read()
    if not tail.endswith(b"\n"):
        run.warnings.append("`metrics.csv` ends mid-row (the run was cut while writing)")
        tail = tail[:tail.rfind(b"\n") + 1]
    rows = tail.splitlines()
    last = rows[-1].decode(errors="replace").split(",") if rows else []
    if header[:2] != ["t", "episode"] or len(last) != len(header) or last == header:
        run.warnings.append(f"`metrics.csv` has no whole row (status {run.status})")
        return
    run.metrics_ok = True
    try:
        recorded = float(last[0]) + _dt(run.folder)
        claimed = float(run.summary.get("duration_s"))  # type: ignore[union-attr, arg-type]
    except (TypeError, ValueError):
        return
    if abs(recorded - claimed) > 1.5 * _dt(run.folder):
        run.warnings.append(f"`metrics.csv` ends at t = {recorded:.3f} s but summary.csv "
                            f"says duration_s = {claimed:.3f} s")


def inspect_run(folder: Path, require_summary: bool, quick: bool = False) -> RunInput:
    """Check the inputs of one run folder (see the module docstring). ``quick`` (a large
    sweep's aggregates, which read no time series and no log): metrics.csv's first and last
    rows only, log.mcap not decoded."""
    run = RunInput(folder)
    try:
        run.summary = read_summary(folder)
    except ReportError as e:
        if require_summary:
            raise
        run.problem = str(e).split(": ", 1)[1]
        return run
    from bipedrl.recording.columns import SUMMARY_COLUMNS

    missing = [c for c in SUMMARY_COLUMNS if c not in run.summary.index]
    if missing:  # an older or edited summary.csv: its tables have blanks there
        text = (f"`summary.csv` lacks the column(s) {', '.join(missing)}: blank in the "
                "tables")
        run.warnings.append(text)
        log.warning("%s: %s", folder / "summary.csv", text.replace("`", ""))
    if quick:
        _check_metrics_end(run)
        return run
    _check_metrics(run)
    _check_mcap(run)
    return run


def unfinished_run(folder: Path) -> str | None:
    """Why ``folder`` is a run folder without summary.csv (a run still going, or one killed
    before its end), or None when it does not look like a run folder."""
    import time

    if (folder / "multirun.yaml").exists() or not any(
            (folder / n).exists() for n in (".hydra", "metrics.csv", "bipedrl.log")):
        return None
    stamps = [p.stat().st_mtime for p in (folder / "metrics.csv", folder / "log.mcap",
                                          folder / "bipedrl.log") if p.exists()]
    age = time.time() - max(stamps) if stamps else None
    if age is not None and age < 60:
        return (f"{folder}: the run is still running (no summary.csv yet; its files were "
                f"written {age:.0f} s ago); report it when it has ended")
    return (f"{folder}: a run folder without summary.csv: still running, or stopped before "
            "its end (killed)")


def remove_stale_staging(folder: Path) -> list[Path]:
    """Delete the staging folders of reports whose process is gone (a SIGKILLed report
    leaves ``.report-staging-<pid>/``); returns them."""
    gone = []
    for p in folder.glob(f"{STAGING_PREFIX}*"):
        pid_text = p.name[len(STAGING_PREFIX):]
        if not pid_text.isdigit() or int(pid_text) == os.getpid():
            continue
        try:
            os.kill(int(pid_text), 0)
            continue  # that report is still drawing
        except ProcessLookupError:
            pass
        except PermissionError:  # another user's live process
            continue
        shutil.rmtree(p, ignore_errors=True)
        gone.append(p)
    return gone


def stage(run: RunInput, into: Path) -> Path:
    """The staging view of ``run`` at ``into``: links to its files (not figures/, report.md),
    a cleaned metrics.csv, no unreadable log.mcap."""
    into.mkdir(parents=True)
    for entry in run.folder.iterdir():
        name = entry.name
        if name in ("figures", "report.md") or name.startswith(STAGING_PREFIX):
            continue
        if not (entry.is_file() or entry.is_dir()):  # e.g. a link to /dev/full
            continue
        if name == "metrics.csv" and run.cleaned_metrics is not None:
            (into / name).write_bytes(run.cleaned_metrics)
        elif name == "log.mcap" and not run.mcap_ok:
            continue
        elif name == "metrics.csv" and not run.metrics_ok:
            continue
        else:
            os.symlink(entry.resolve(), into / name)
    return into


def publish(staging: Path, folder: Path) -> None:
    """Move ``staging/figures`` and ``staging/report.md`` into ``folder``: the old figures/
    goes aside first, then the new one takes its name (a rename each), then the old one is
    deleted."""
    new_figs, old_figs = staging / "figures", folder / "figures"
    trash = staging / "old-figures"
    if old_figs.exists():
        os.rename(old_figs, trash)
    if new_figs.is_dir():
        os.rename(new_figs, old_figs)
    os.replace(staging / "report.md", folder / "report.md")
    shutil.rmtree(trash, ignore_errors=True)
