"""Issue 14, with real processes: a full disk (a real /dev/full link, a real ``ulimit -f``),
SIGKILL of the main process, Ctrl-C twice, run folders started together, a bad output path.

Each test starts ``python -m bipedrl`` (or a few lines of Python calling ``run``) as a child
of the test, with the test's PYTHONPATH, and checks what is left on disk. Deadlines are
generous where they only guard against a hang; the ones the issue names (5 s after a write
error, 1 s after the parent's death) are measured from the event itself.
"""

from __future__ import annotations

import os
import resource
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from bipedrl.recording.reader import read_topic

PER_STEP_TOPICS = ("/joint_states", "/torques", "/tracking", "/sole_forces", "/zmp", "/com",
                   "/learning")


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONUNBUFFERED="1")


def _bipedrl(*args: str, cwd: Path, timeout: float = 120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bipedrl", *args], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=timeout, **kw)


def _popen(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "bipedrl", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(pred, timeout: float, what: str, poll: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _metrics_bigger_than(folder: Path, size: int):
    def pred() -> bool:
        p = folder / "metrics.csv"
        return p.is_file() and p.stat().st_size > size
    return pred


def _no_traceback(text: str) -> None:
    assert "Traceback" not in text, text[-3000:]


# 1. a write error ------------------------------------------------------------------------

RUN_INTO = textwrap.dedent("""
    import logging, sys, time
    logging.basicConfig(format="%(created).3f %(levelname)s %(message)s", level=logging.INFO)
    from bipedrl.config import Config, ContactConfig
    from bipedrl.experiment.run import run
    cfg = Config(name="stand", duration=float(sys.argv[2]), contact=ContactConfig(kind="footpad"))
    cfg.recording.progress = "off"
    s = run(cfg.validate(), sys.argv[1])
    print("STATUS", s["status"], flush=True)
    sys.exit(0 if s["status"] in ("completed", "fell") else 1)
""")


def test_full_disk_ends_the_run_with_status_error(tmp_path: Path) -> None:
    """metrics.csv and log.mcap linked to /dev/full (every write: ENOSPC). Seen: the writer
    child died, the parent logged status=completed and then blocked for ever in a pipe
    write. Now: the run stops within 5 s of the error, exit 1, status error in summary.csv,
    and the file and the cause in one line."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    for name in ("metrics.csv", "log.mcap"):
        (run_dir / name).symlink_to("/dev/full")
    p = subprocess.Popen([sys.executable, "-c", RUN_INTO, str(run_dir), "60"], cwd=tmp_path,
                         env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = p.communicate(timeout=120)  # a hang (the old behaviour) fails here
    finally:
        p.kill()
    t_end = time.time()
    assert p.returncode == 1, err[-3000:]
    _no_traceback(err)
    errors = [ln for ln in err.splitlines() if " ERROR " in ln]
    assert errors, err[-3000:]
    first = errors[0]
    assert "No space left on device" in first
    assert str(run_dir / "log.mcap") in first or str(run_dir / "metrics.csv") in first
    t_error = float(first.split()[0])
    assert t_end - t_error < 5.0, f"{t_end - t_error:.1f} s from the write error to the end"
    s = pd.read_csv(run_dir / "summary.csv").iloc[0]
    assert s["status"] == "error"
    assert s["duration_s"] < 5.0  # it stopped at the error, not after the 60 s asked for


def _fsize_limit(nbytes: int):
    def apply() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return apply


def test_file_size_limit_fails_one_job_and_the_sweep_goes_on(tmp_path: Path) -> None:
    """``ulimit -f 1024`` (1 MiB): the 0.8 s job's metrics.csv (≈ 1.6 MB) passes the limit,
    the 0.05 s job's does not. Seen: a sweep stalled on the first. Now: that job ends with
    status error ("File too large", one line), the next job runs, and the exit status says a
    job failed."""
    sweep = tmp_path / "sweep"
    r = _bipedrl("run", "-m", "experiment=stand", "duration=0.8,0.05",
                 f"hydra.sweep.dir={sweep}", cwd=tmp_path, timeout=180,
                 preexec_fn=_fsize_limit(1024 * 1024))
    assert r.returncode == 1, r.stderr[-3000:]
    _no_traceback(r.stdout + r.stderr)
    big, small = sorted(p for p in sweep.iterdir() if p.is_dir())
    assert pd.read_csv(big / "summary.csv")["status"].iloc[0] == "error"
    assert pd.read_csv(small / "summary.csv")["status"].iloc[0] == "completed"
    lines = [ln for ln in (r.stdout + r.stderr).splitlines() if "File too large" in ln]
    assert lines and str(big) in lines[0], r.stdout[-3000:] + r.stderr[-3000:]
    assert "1 job(s) failed" in r.stderr


# 2. SIGKILL of the main process -----------------------------------------------------------

def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(x) for x in path.read_text().split()] if path.exists() else []


def _gone(pid: int) -> bool:
    """The process has ended (no such pid, or a zombie waiting for its new parent)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return True
    return stat.rsplit(")", 1)[1].split()[0] in ("Z", "X")


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux /proc")
def test_sigkill_of_the_main_process_ends_the_writer_with_finished_files(tmp_path: Path) -> None:
    """Seen (4 of 4): the writer child stayed blocked in a pipe read for minutes, never
    finishing log.mcap (no footer, topics uneven) or metrics.csv. Now: it ends within 1 s of
    its parent's death, log.mcap has its footer and every per-step topic the same messages,
    and metrics.csv ends at a whole row, the same rows as the MCAP."""
    from mcap.reader import make_reader

    folder = tmp_path / "run"
    p = _popen("run", "experiment=stand", "duration=60", f"hydra.run.dir={folder}",
               cwd=tmp_path)
    writer = None
    try:
        _wait_for(_metrics_bigger_than(folder, 300_000), 90, "the run to record")
        (writer,) = _wait_for(lambda: _children(p.pid), 10, "the writer child")
        p.send_signal(signal.SIGKILL)
        t_kill = time.monotonic()
        p.wait(timeout=10)
        _wait_for(lambda: _gone(writer), 10, "the writer to end", poll=0.01)
        took = time.monotonic() - t_kill
    finally:
        p.kill()
        if writer is not None and not _gone(writer):
            os.kill(writer, signal.SIGKILL)
    print(f"writer ended {took:.3f} s after its parent")
    assert took < 1.0, f"the writer ended {took:.2f} s after its parent"
    with open(folder / "log.mcap", "rb") as f:
        summary = make_reader(f).get_summary()  # needs the footer and summary section
    assert summary is not None
    counts = {summary.channels[c].topic: n
              for c, n in summary.statistics.channel_message_counts.items()}
    per_step = {counts[t] for t in PER_STEP_TOPICS}
    assert len(per_step) == 1, counts
    text = (folder / "metrics.csv").read_bytes()
    assert text.endswith(b"\n")
    m = pd.read_csv(folder / "metrics.csv")
    assert len(m) == per_step.pop() > 0
    assert len(read_topic(folder / "log.mcap", "/zmp")) == len(m)


# 6. Ctrl-C twice ---------------------------------------------------------------------------

def test_ctrl_c_twice_still_writes_the_summary(tmp_path: Path) -> None:
    """Seen (1 of 3): a second Ctrl-C 50 ms after the first cut the shutdown and lost
    summary.csv, with a traceback. Four SIGINTs 50 ms apart: summary.csv says interrupted,
    every recorded step is in metrics.csv and log.mcap, exit 130, no traceback."""
    from datetime import datetime, timedelta

    base, now = tmp_path / "runs" / "stand", datetime.now()
    for sec in range(120):  # the default folder's name is taken: the run must use <time>_2
        taken = base / (now + timedelta(seconds=sec)).strftime("%Y-%m-%d_%H-%M-%S")
        taken.mkdir(parents=True)
        (taken / "someone_else.txt").write_text("not yours\n")
    p = _popen("run", "experiment=stand", "duration=60", cwd=tmp_path)
    try:
        (folder,) = _wait_for(lambda: [f.parent for f in base.glob("*_2/metrics.csv")], 90,
                              "the run to start")
        _wait_for(_metrics_bigger_than(folder, 300_000), 90, "the run to record")
        for _ in range(4):
            p.send_signal(signal.SIGINT)
            time.sleep(0.05)
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    _no_traceback(out + err)
    assert p.returncode == 130, err[-3000:]
    s = pd.read_csv(folder / "summary.csv").iloc[0]
    assert s["status"] == "interrupted"
    m = pd.read_csv(folder / "metrics.csv")
    assert len(m) == round(s["duration_s"] / 0.001)
    assert len(read_topic(folder / "log.mcap", "/zmp")) == len(m)
    assert not (folder / "someone_else.txt").exists()


# 3. run folders ----------------------------------------------------------------------------

RACE = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from bipedrl.rundir import claim_default
    base, start, n = Path(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
    while time.time() < start:  # both processes start claiming at the same instant
        pass
    for k in range(n):
        print(claim_default("hydra.run.dir", base / f"t{k}"), flush=True)
""")


def test_runs_started_together_never_share_a_folder(tmp_path: Path) -> None:
    """Seen: two runs started in the same second logged the same folder and both exited 0.
    Two processes claim the same 40 time-stamped names at the same instant: every folder
    goes to exactly one of them (the other gets the next suffix)."""
    start = time.time() + 2.0
    procs = [subprocess.Popen([sys.executable, "-c", RACE, str(tmp_path / "runs"), str(start),
                               "40"], env=_env(), stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    try:
        outs = [p.communicate(timeout=60)[0].split() for p in procs]
    finally:
        for p in procs:
            p.kill()
    assert all(p.returncode == 0 for p in procs)
    claimed = outs[0] + outs[1]
    assert len(claimed) == 80 and len(set(claimed)) == 80  # never shared
    assert all((Path(c) / ".hydra").is_dir() for c in claimed)
    assert {Path(c).name for c in claimed} == {f"t{k}{s}" for k in range(40) for s in ("", "_2")}


def test_existing_folder_refused_unless_overwrite(tmp_path: Path, capsys) -> None:
    """Seen: a second run into a folder replaced some files and kept the old report.md,
    figures/ and policy.pt. Now: refused in one line (exit 2, nothing touched); with
    --overwrite the old folder is replaced as a whole."""
    folder = tmp_path / "run"
    (folder / ".hydra").mkdir(parents=True)
    (folder / "figures").mkdir()
    for name in ("report.md", "policy.pt", "summary.csv", "figures/old.png"):
        (folder / name).write_text("old\n")
    from bipedrl import rundir
    from bipedrl.cli import main

    assert main(["run", "experiment=stand", f"hydra.run.dir={folder}"]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "--overwrite" in lines[0] and str(folder) in lines[0], lines
    assert (folder / "summary.csv").read_text() == "old\n"

    assert rundir.claim_named("hydra.run.dir", folder, overwrite=True) == folder
    assert [p.name for p in folder.iterdir()] == [".hydra"]  # claimed, the old files gone
    assert not list((folder / ".hydra").iterdir())
    assert not list(tmp_path.glob(".run.replaced-*"))


def test_claimed_folder_goes_among_the_overrides_not_after_a_flag(tmp_path: Path) -> None:
    """Seen: ``bipedrl run experiment=x --config-name config`` failed with "unrecognized
    arguments": the claimed folder was appended after the flag's value, outside Hydra's run of
    positional overrides. It now follows the last override; without flags it stays last."""
    from bipedrl import rundir
    from bipedrl.config import conf_dir

    out = tmp_path / "r"
    for argv, want in (
            (["experiment=stand", "--config-name", "config", f"hydra.run.dir={out}1"],
             ["experiment=stand", "<dir>", "--config-name", "config"]),
            (["experiment=stand", f"hydra.run.dir={out}2"], ["experiment=stand", "<dir>"]),
            (["--config-name", "config", f"hydra.run.dir={out}3"],
             ["--config-name", "config", "<dir>"])):
        args, folder = rundir.claim_output(argv, ["experiment=stand"], False, False,
                                            conf_dir())
        assert [a if not a.startswith("hydra.run.dir=") else "<dir>" for a in args] == want
        assert folder.is_dir() and f"hydra.run.dir='{folder}'" in args


def test_overwrite_deletes_only_bipedrl_folders(tmp_path: Path) -> None:
    from bipedrl.cli import main

    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("keep me\n")
    assert main(["run", "experiment=stand", f"hydra.run.dir={folder}", "--overwrite"]) == 2
    assert (folder / "thesis.tex").read_text() == "keep me\n"


# 7. a bad output path ----------------------------------------------------------------------

def test_output_path_that_cannot_be_created_is_one_line(tmp_path: Path) -> None:
    """Seen: a 15-line traceback for hydra.run.dir=/proc/nope."""
    r = _bipedrl("run", "experiment=stand", "duration=0.1", "hydra.run.dir=/proc/nope/run",
                 cwd=tmp_path)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "hydra.run.dir=/proc/nope/run" in lines[0], r.stderr


def test_output_path_under_a_file_is_one_line(tmp_path: Path, capsys) -> None:
    from bipedrl.cli import main

    (tmp_path / "afile").write_text("x")
    for key, args in (("hydra.run.dir", []), ("hydra.sweep.dir", ["-m"])):
        assert main(["run", *args, "experiment=stand", f"{key}={tmp_path}/afile/run"]) == 2
        lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
        assert len(lines) == 1 and f"{tmp_path}/afile is a file" in lines[0], lines


# 4. nonsense values ------------------------------------------------------------------------

def test_nan_slope_stops_before_anything_runs(tmp_path: Path) -> None:
    """Seen: terrain.slope_x_deg=nan ended in "SVD did not converge" (a traceback)."""
    r = _bipedrl("run", "experiment=stand", "terrain.slope_x_deg=nan", cwd=tmp_path)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert "terrain.slope_x_deg=nan" in lines[0] and "[-20, 20]" in lines[0]
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize(("override", "needle"), [
    ("duration=nan", "[0, 600]"),
    ("duration=inf", "[0, 600]"),
    ("gait.dt=0", "(0, 0.01]"),
    ("robot.model_mass_scale=-1", "(0, 10]"),
    ("robot.model_mass_scale=nan", "(0, 10]"),
    ("disturbance.payload_kg=-100", "[0, 200]"),
    ("disturbance.pushes=[{link:nope,start:0.5}]", "upper_trunk"),
    ("disturbance.pushes=[{lnk:upper_trunk}]", "link, force, point, start, duration"),
    ("seed=-1", "[0, 4294967295]"),
    ("experiment=flat_halfstep gait.step_period=0", "[0.2, 5]"),
])
def test_nonsense_values_stop_with_the_key_and_its_range(tmp_path: Path, capsys,
                                                         override: str, needle: str) -> None:
    from bipedrl.cli import main

    args = override.split() if override.startswith("experiment=") else ["experiment=stand",
                                                                         override]
    assert main(["run", *args, f"hydra.run.dir={tmp_path}/run"]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(lines) == 1, lines
    key = override.split()[-1].split("=")[0]
    assert key in lines[0] and needle in lines[0], lines[0]
    assert not (tmp_path / "run").exists()


# 5. bipedrl report on damaged folders --------------------------------------------------------

@pytest.fixture(scope="module")
def stand_folder(tmp_path_factory) -> Path:
    from bipedrl.config import Config, ContactConfig
    from bipedrl.experiment.run import run

    out = tmp_path_factory.mktemp("stand")
    cfg = Config(name="stand", duration=0.3, contact=ContactConfig(kind="footpad"))
    cfg.recording.progress = "off"
    run(cfg.validate(), out, in_process_writer=True)
    return out


def _copy(src: Path, dst: Path, **summary) -> Path:
    import shutil

    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("figures", "report.md"))
    if summary:
        s = pd.read_csv(dst / "summary.csv")
        for k, v in summary.items():
            s[k] = v
        s.to_csv(dst / "summary.csv", index=False)
    return dst


def _as_gait_run(folder: Path) -> None:
    """Mark the rows as single support, so that the report draws the gait figures, and with
    them the stick figure read from log.mcap."""
    m = pd.read_csv(folder / "metrics.csv")
    m["phase"] = "ssp"
    m.to_csv(folder / "metrics.csv", index=False)


def test_report_of_a_corrupt_mcap_warns_and_draws_the_rest(tmp_path: Path,
                                                            stand_folder: Path) -> None:
    """Seen: a ZstdError traceback, figures/ half written, no report.md."""
    from bipedrl.report import make_report

    run = _copy(stand_folder, tmp_path / "run")
    _as_gait_run(run)
    raw = bytearray((run / "log.mcap").read_bytes())
    frame = raw.find(b"\x28\xb5\x2f\xfd", len(raw) // 3)  # a zstd frame: a chunk's data
    assert frame > 0
    raw[frame + 64:frame + 1088] = bytes(1024)  # the record framing stays, the data is gone
    (run / "log.mcap").write_bytes(bytes(raw))
    paths = make_report(run)
    md = (run / "report.md").read_text()
    assert "## Warnings" in md and "`log.mcap` is unreadable" in md
    names = {p.name for p in paths}
    assert {"fig08_zmp_err_x.png", "fig10_dq.png", "zmp.png"} <= names
    assert "stick_real.png" not in names
    assert sorted(p.name for p in (run / "figures").iterdir()) == sorted(names - {"report.md"})
    assert not list(run.glob(".report-staging-*"))


def test_reading_a_damaged_mcap_warns(tmp_path: Path, stand_folder: Path, caplog) -> None:
    """A finished log.mcap with a damaged chunk: read_topic gives the messages before the
    damage and says so; a file cut short (no footer) gives its complete chunks silently."""
    from bipedrl.recording.reader import read_topic

    whole = read_topic(stand_folder / "log.mcap", "/zmp")
    raw = bytearray((stand_folder / "log.mcap").read_bytes())
    frame = raw.find(b"\x28\xb5\x2f\xfd", len(raw) // 3)
    damaged = bytearray(raw)
    damaged[frame + 64:frame + 1088] = bytes(1024)
    (tmp_path / "damaged.mcap").write_bytes(bytes(damaged))
    with caplog.at_level("WARNING", logger="bipedrl"):
        part = read_topic(tmp_path / "damaged.mcap", "/zmp")
    assert len(part) < len(whole)
    assert any("damaged" in r.getMessage() for r in caplog.records)
    caplog.clear()
    (tmp_path / "cut.mcap").write_bytes(bytes(raw[:frame + 64]))
    with caplog.at_level("WARNING", logger="bipedrl"):
        cut = read_topic(tmp_path / "cut.mcap", "/zmp")
    assert len(cut) < len(whole) and not caplog.records


def test_report_that_fails_half_way_leaves_the_old_report(tmp_path: Path, stand_folder: Path,
                                                           monkeypatch) -> None:
    import bipedrl.report as rep
    from bipedrl.report import ReportError, make_report

    run = _copy(stand_folder, tmp_path / "run")
    make_report(run)
    before = sorted(p.name for p in (run / "figures").iterdir())
    md = (run / "report.md").read_text()
    real = rep.run_figures

    def half(view: Path):  # draw, then fail: figures exist in the staging view only
        real(view)
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(rep, "run_figures", half)
    with pytest.raises(ReportError, match="disk on fire"):
        make_report(run)
    assert sorted(p.name for p in (run / "figures").iterdir()) == before
    assert (run / "report.md").read_text() == md
    assert not list(run.glob(".report-staging-*"))


def test_report_of_a_run_cut_mid_row_warns(tmp_path: Path, stand_folder: Path) -> None:
    """Seen: figures from partial data, no warning, the table showing the full run."""
    from bipedrl.report import make_report

    run = _copy(stand_folder, tmp_path / "run")
    raw = (run / "metrics.csv").read_bytes()
    (run / "metrics.csv").write_bytes(raw[: len(raw) // 2])  # mid-row, certainly
    assert not raw[: len(raw) // 2].endswith(b"\n")
    make_report(run)
    md = (run / "report.md").read_text()
    assert "`metrics.csv` ends mid-row" in md
    assert "summary.csv says duration_s = 0.300 s" in md


def test_report_of_a_failed_run(tmp_path: Path, stand_folder: Path) -> None:
    """Seen: a TypeError for a run with status error (no metrics behind it)."""
    from bipedrl.report import make_report

    run = _copy(stand_folder, tmp_path / "run", status="error")
    (run / "metrics.csv").unlink()
    (run / "log.mcap").unlink()
    make_report(run)
    md = (run / "report.md").read_text()
    assert "`metrics.csv` is missing (status error): no figures" in md
    assert "| error |" in md


def test_sweep_report_lists_failed_fell_and_missing_jobs_and_averages_none_of_them(
        tmp_path: Path, stand_folder: Path) -> None:
    """Seen: a job without summary.csv silently missing, a failed job averaged."""
    from bipedrl.report import make_report

    sweep = tmp_path / "multirun"
    _copy(stand_folder, sweep / "0_seed=0")
    _copy(stand_folder, sweep / "1_seed=1", seed=1)
    _copy(stand_folder, sweep / "2_seed=2", seed=2, status="error", zmp_err_rms_x=1e6)
    _copy(stand_folder, sweep / "3_seed=3", seed=3, status="fell", zmp_err_rms_x=1e6)
    (sweep / "4_seed=4" / ".hydra").mkdir(parents=True)  # started, never wrote a summary
    make_report(sweep)
    md = (sweep / "report.md").read_text()
    head, rest = md.split("## Not averaged", 1)
    listed, compare = rest.split("## Comparison over seeds", 1)
    for job, why in (("2_seed=2", "status error"), ("3_seed=3", "status fell"),
                     ("4_seed=4", "no such file")):
        assert f"`{job}`: {why}" in listed, listed
    row = next(ln for ln in compare.splitlines() if ln.startswith("| stand |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[5:8] == ["", "2", "0"]  # no variant; n = 2 runs averaged, none fell
    assert "1e+06" not in compare and "1e6" not in compare


def test_report_of_an_unreadable_summary_is_one_line(tmp_path: Path,
                                                      stand_folder: Path) -> None:
    run = _copy(stand_folder, tmp_path / "run")
    (run / "summary.csv").write_text("")
    r = _bipedrl("report", str(run), cwd=tmp_path)
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "summary.csv" in lines[0], r.stderr
    assert not (run / "figures").exists() and not (run / "report.md").exists()


def test_a_killed_writer_child_is_an_error_not_a_hang(tmp_path: Path) -> None:
    """SIGKILL of the writer child alone: the parent's next batch raises WriterError (one line)
    instead of blocking on a queue nobody reads, and close() writes summary.csv (error)."""
    import numpy as np

    from bipedrl.recording.columns import COL, N_METRICS
    from bipedrl.recording.writer import RunWriter, WriterError

    w = RunWriter(tmp_path, "x: 1", ["pelvis"])
    rows = np.zeros((250, N_METRICS))
    rows[:, COL["t"]] = np.arange(250) * 1e-3
    w.rows(rows)
    os.kill(w._proc.pid, signal.SIGKILL)  # type: ignore[union-attr]
    t0 = time.monotonic()
    with pytest.raises(WriterError, match="writer process ended"):
        for _ in range(1000):  # the queue holds 64 batches: it must fail before it fills
            w.rows(rows)
    assert time.monotonic() - t0 < 30
    meta = {"experiment": "stand", "controller": "c", "contact": "rigid", "seed": 0,
            "status": "completed", "episodes": 1, "wall_time_s": 1.0}
    with pytest.raises(WriterError):
        w.close(meta)
    assert pd.read_csv(tmp_path / "summary.csv")["status"].iloc[0] == "error"


def test_a_ctrl_c_after_the_run_put_back_the_cli_handler_only_says_stopping(capfd) -> None:
    """Seen under load: the run's first Ctrl-C stopped it, the run put back the handler it had
    found, and a later Ctrl-C (default handler) raised inside the CLI's own exit path, with a
    traceback. The CLI's install is marked stopping by the run's first Ctrl-C: the later one
    only writes the stopping line."""
    from bipedrl.interrupts import STOPPING, StopOnce

    outer = StopOnce().install()  # the CLI's
    try:
        inner = StopOnce().install()  # the run's
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.5)  # the handler runs at the next bytecode
        inner.restore()
        assert outer.stopping
        os.kill(os.getpid(), signal.SIGINT)  # would raise KeyboardInterrupt if not stopping
        time.sleep(0.2)
    finally:
        outer.restore()
    assert STOPPING.decode() in capfd.readouterr().err
