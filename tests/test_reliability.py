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
    from bipedrl.experiment import run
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
    """``ulimit -f 2048`` (2 MiB): the 1.5 s job's metrics.csv (≈ 2.9 MB) passes the limit,
    the 0.2 s job's does not. Seen: a sweep stalled on the first. Now: that job ends with
    status error ("File too large", one line), the next job runs, and the exit status says a
    job failed."""
    sweep = tmp_path / "sweep"
    r = _bipedrl("run", "-m", "experiment=stand", "duration=1.5,0.2",
                 f"hydra.sweep.dir={sweep}", cwd=tmp_path, timeout=180,
                 preexec_fn=_fsize_limit(2048 * 1024))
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
    folder = tmp_path / "run"
    p = _popen("run", "experiment=stand", "duration=60", f"hydra.run.dir={folder}",
               cwd=tmp_path)
    try:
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
