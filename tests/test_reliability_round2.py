"""Issue 30, with real processes where a process is involved: the gait cache heals itself,
user experiments run, memory stays flat, long work shows progress, values that do not apply
stay empty, reports are interrupted and cleaned up properly.

Each process test starts ``python -m bipedrl`` (or a few lines of Python) as a child of the
test, with the test's PYTHONPATH, and checks its exit status, its stderr and what is left on
disk.
"""

from __future__ import annotations

import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest


def _env(**extra: str) -> dict[str, str]:
    return dict(os.environ, PYTHONUNBUFFERED="1", **extra)


def _bipedrl(*args: str, cwd: Path, timeout: float = 180, env: dict | None = None
             ) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bipedrl", *args], cwd=cwd,
                          env=env or _env(), capture_output=True, text=True, timeout=timeout)


def _lines(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.strip()]


def _no_traceback(text: str) -> None:
    assert "Traceback" not in text, text[-3000:]


# 1.-3. the gait cache ------------------------------------------------------------------------

PLAN = textwrap.dedent("""
    import logging, sys
    logging.basicConfig(format="%(levelname)s %(message)s", level=logging.WARNING)
    from bipedrl.experiment.gaitcache import cache_dir, cache_key, plan_cached
    from bipedrl.gait.config import GaitConfig
    from bipedrl.robot.params import RobotParams
    cfg = GaitConfig(kind="halfstep", refine_iterations=int(sys.argv[1]))
    g = plan_cached(RobotParams(), cfg)
    print("PLANNED", len(g.t), cache_dir() / (cache_key(RobotParams(), cfg) + ".npz"))
""")


def _plan(cwd: Path, env: dict, refine: int = 0) -> tuple[subprocess.CompletedProcess, Path]:
    r = subprocess.run([sys.executable, "-c", PLAN, str(refine)], cwd=cwd, env=env,
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-3000:]
    _no_traceback(r.stderr)
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("PLANNED"))
    return r, Path(line.split(" ", 2)[2])


def _warnings(r: subprocess.CompletedProcess) -> list[str]:
    return [ln for ln in _lines(r.stderr) if "gait cache" in ln]


def test_a_damaged_or_foreign_cache_entry_is_named_replanned_and_replaced(tmp_path: Path
                                                                           ) -> None:
    """Seen: a truncated entry made every run of that gait exit 1 with BadZipFile, without
    the file's name. Also here: an empty BIPEDRL_CACHE_DIR means the default (it wrote into
    the current folder)."""
    from bipedrl.experiment.gaitcache import load_entry

    home, work = tmp_path / "home", tmp_path / "work"
    home.mkdir()
    work.mkdir()
    env = _env(HOME=str(home), BIPEDRL_CACHE_DIR="")
    env.pop("BIPEDRL_CACHE", None)
    r, entry = _plan(work, env)
    assert entry.parent == home / ".cache" / "bipedrl" / "gait"
    assert entry.is_file() and not list(work.iterdir())  # nothing in the current folder
    assert _warnings(r) == []
    key = entry.stem
    good = entry.read_bytes()
    load_entry(entry, key)
    _, other = _plan(work, env, refine=1)  # another plan: a valid file of another key
    raw = bytearray(good)
    raw[len(raw) // 2] ^= 0xFF  # one byte of the arrays
    damages = {
        "truncated": good[:1000],
        "random bytes": os.urandom(5000),
        "flipped byte": bytes(raw),
        "foreign entry": other.read_bytes(),
    }
    for what, content in damages.items():
        entry.write_bytes(content)
        r, again = _plan(work, env)
        assert again == entry
        warned = _warnings(r)
        assert len(warned) == 1, (what, r.stderr)
        assert str(entry) in warned[0] and "damaged" in warned[0], (what, warned)
        assert load_entry(entry, key) is not None  # replaced by a good entry
        r, _ = _plan(work, env)  # and the next run uses it silently
        assert _warnings(r) == [], (what, r.stderr)
    assert not [p for p in entry.parent.iterdir() if ".tmp" in p.name]


def test_an_unusable_cache_folder_warns_once_and_the_run_goes_on(tmp_path: Path) -> None:
    """Seen: PermissionError on the temporary file after the plan was made."""
    a_file = tmp_path / "not_a_folder"
    a_file.write_text("x")
    places = [a_file, Path("/proc/bipedrl-cache")]
    if os.geteuid() != 0:  # root writes into a read-only folder anyway
        ro = tmp_path / "ro"
        (ro / "gait").mkdir(parents=True)
        (ro / "gait").chmod(0o500)
        places.append(ro)
    for place in places:
        r, entry = _plan(tmp_path, _env(BIPEDRL_CACHE_DIR=str(place)))
        warned = _warnings(r)
        assert len(warned) == 1, (place, r.stderr)
        assert "running without the cache" in warned[0] and str(place) in warned[0]
        assert not entry.exists()


def test_the_cache_key_covers_every_module_the_planner_imports(monkeypatch) -> None:
    """Seen: robot/params.py, robot/joints.py, state.py and the library versions were not in
    the key. Every bipedrl module that importing the planner loads (a real interpreter) is
    hashed, and the versions of numpy and pinocchio are in the key."""
    from bipedrl.experiment import gaitcache
    from bipedrl.gait.config import GaitConfig
    from bipedrl.robot.params import RobotParams

    files, external = gaitcache.planner_sources()
    code = "import sys, bipedrl.gait.nominal; print('\\n'.join(sorted(m.__file__ for n, m in " \
           "sys.modules.items() if n.startswith('bipedrl') and getattr(m, '__file__', None))))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env=_env(), timeout=120)
    loaded = {Path(p).resolve() for p in r.stdout.split()}
    assert loaded and loaded <= {f.resolve() for f in files}
    names = {f.relative_to(gaitcache._PKG).as_posix() for f in files}
    assert {"robot/params.py", "robot/joints.py", "state.py", "robot/urdf.py",
            "model/kinematics.py", "gait/nominal.py"} <= names
    assert {"numpy", "pinocchio"} <= set(external)
    cfg, params = GaitConfig(kind="halfstep"), RobotParams()
    key = gaitcache.cache_key(params, cfg)
    real = gaitcache._version
    monkeypatch.setattr(gaitcache, "_version",
                        lambda top: real(top) + ("+other" if top == "pinocchio" else ""))
    gaitcache._code_digest.cache_clear()
    try:
        assert gaitcache.cache_key(params, cfg) != key  # another Pinocchio: another plan
    finally:
        monkeypatch.undo()
        gaitcache._code_digest.cache_clear()
    assert gaitcache.cache_key(params, cfg) == key


# 4. user experiments -------------------------------------------------------------------------

def _user_conf(root: Path) -> Path:
    d = root / "myconf"
    (d / "experiment").mkdir(parents=True)
    (d / "experiment" / "mystand.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /contact: footpad\nname: mystand\n"
        "duration: 0.01\n")
    return d


def test_a_user_experiment_runs_with_config_dir(tmp_path: Path) -> None:
    """Seen: `bipedrl run --config-dir myconf experiment=mystand` exited 2, no such option."""
    conf = _user_conf(tmp_path)
    r = _bipedrl("run", "--config-dir", str(conf), "experiment=mystand",
                 f"hydra.run.dir={tmp_path / 'out'}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    s = pd.read_csv(tmp_path / "out" / "summary.csv").iloc[0]
    assert s["experiment"] == "mystand" and s["status"] == "completed"
    assert s["contact"] == "footpad" and float(s["duration_s"]) == pytest.approx(0.01)
    r = _bipedrl("run", f"hydra.searchpath=[file://{conf}]", "experiment=mystand", "--cfg",
                 "job", cwd=tmp_path)  # Hydra's other way: the search path
    assert r.returncode == 0, r.stderr[-3000:]
    assert "name: mystand" in r.stdout


@pytest.mark.parametrize("cfg_job", [False, True])
def test_user_config_errors_are_one_line_naming_the_file(tmp_path: Path, cfg_job: bool
                                                         ) -> None:
    """A file with a built-in's name (silently ignored before), a YAML syntax error (an 89-line
    traceback under --cfg job), a wrong or missing `# @package` header (Hydra's multi-line
    error): one line naming the file, exit 2, nothing run."""
    conf = _user_conf(tmp_path)
    ex = conf / "experiment"
    (ex / "stand.yaml").write_text("# @package _global_\nname: stand\nduration: 0.02\n")
    (ex / "broken.yaml").write_text("# @package _global_\nname: broken\nduration: [1, 2\n")
    (ex / "wrongpkg.yaml").write_text("# @package _globl_\nname: wrongpkg\n")
    (ex / "nohead.yaml").write_text("name: nohead\n")
    extra = ["--cfg", "job"] if cfg_job else []
    cases = {"stand": ("stand.yaml", "built-in experiment 'stand'"),
             "broken": ("broken.yaml", "YAML syntax error at line"),
             "wrongpkg": ("wrongpkg.yaml", "'# @package _global_'"),
             "nohead": ("nohead.yaml", "no header")}
    for name, (file, words) in cases.items():
        if name != "stand":  # the shadowing file is refused whatever runs: set it aside
            (ex / "stand.yaml").rename(tmp_path / "stand.yaml")
        r = _bipedrl("run", "--config-dir", str(conf), f"experiment={name}",
                     f"hydra.run.dir={tmp_path / name}", *extra, cwd=tmp_path)
        if name != "stand":
            (tmp_path / "stand.yaml").rename(ex / "stand.yaml")
        assert r.returncode == 2, (name, r.stderr[-2000:])
        _no_traceback(r.stderr)
        lines = _lines(r.stderr)
        assert len(lines) == 1, (name, lines)
        assert str(ex / file) in lines[0] and words in lines[0], (name, lines)
        assert not (tmp_path / name).exists()


def test_cfg_job_with_an_unknown_key_is_the_one_line_error(tmp_path: Path) -> None:
    r = _bipedrl("run", "experiment=stand", "nosuchkey=1", "--cfg", "job", cwd=tmp_path)
    assert r.returncode == 2
    _no_traceback(r.stderr)
    lines = _lines(r.stderr)
    assert len(lines) == 1 and "unknown key 'nosuchkey'" in lines[0], lines


# 5. memory that does not grow with the run ---------------------------------------------------

def _synthetic_rows(n: int, rng: np.random.Generator, dt: float = 0.001) -> np.ndarray:
    """Metric rows (n, N_METRICS) of a made-up walk: alternating single and double support,
    feet landing, ZMP errors with gaps (nan), saturation now and then."""
    from bipedrl.recording.columns import COL, N_METRICS, PHASES, SUPPORTS

    rows = rng.normal(size=(n, N_METRICS))
    k = np.arange(n)
    rows[:, COL["t"]] = k * dt
    rows[:, COL["episode"]] = 0
    cycle = (k // 400) % 4  # ssp left, dsp, ssp right, dsp
    rows[:, COL["phase"]] = np.where(cycle % 2 == 0, PHASES.index("ssp"), PHASES.index("dsp"))
    left_on = cycle != 2
    right_on = cycle != 0
    rows[:, COL["fz_left"]] = np.where(left_on, 380 + 30 * rng.random(n), 0.5 * rng.random(n))
    rows[:, COL["fz_right"]] = np.where(right_on, 380 + 30 * rng.random(n), 0.5 * rng.random(n))
    rows[:, COL["support"]] = np.where(left_on & right_on, SUPPORTS.index("double"),
                                       np.where(left_on, SUPPORTS.index("left"),
                                                SUPPORTS.index("right")))
    gaps = rng.random(n) < 0.05
    rows[gaps, COL["zmp_err_x"]] = np.nan
    rows[rng.random(n) < 0.02, COL["zmp_margin"]] = np.nan
    rows[:, COL["in_safety_zone"]] = (rng.random(n) < 0.8).astype(float)
    rows[:, COL["n_saturated"]] = (rng.random(n) < 0.1) * 2.0
    return rows


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y and type(x) is type(y), (k, x, y)  # bit for bit


@pytest.mark.parametrize("gait", [True, False])
def test_the_incremental_summary_is_bit_for_bit_the_summary_of_all_rows(gait: bool) -> None:
    from bipedrl.recording.columns import COL, PHASES
    from bipedrl.recording.steps import steps_from_rows
    from bipedrl.recording.summary import SummaryAccumulator, summarize

    rng = np.random.default_rng(7)
    rows = _synthetic_rows(7321, rng)
    if not gait:
        rows[:, COL["phase"]] = PHASES.index("stand")
    meta = {"status": "completed", "wall_time_s": 3.25, "experiment": "x"}
    whole = summarize(rows, meta, 0.001)
    for sizes in ([250] * 40, list(rng.integers(1, 900, size=40))):
        acc = SummaryAccumulator(keep_steps=gait)
        i = 0
        for m in sizes:
            acc.add(rows[i:i + m])
            i += m
            if i >= len(rows):
                break
        acc.add(rows[i:])
        _same(acc.result(meta, 0.001), whole)
        if gait:
            steps = acc.steps()
            assert steps is not None and len(steps) > 5
            assert pd.DataFrame(steps).equals(pd.DataFrame(steps_from_rows(rows)))
        else:
            assert acc.steps() is None
    if gait:
        assert math.isfinite(whole["impact_peak_fz"])


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_the_writer_process_does_not_grow_with_the_rows(tmp_path: Path) -> None:
    """Seen: the writer child kept every row of the episode, 178 → 247 MB over 40 s of a
    stand (1.3 kB a step). Fed 400 s of rows here (in the real child process, no MCAP), its
    RSS grows by less than 16 MB (the 16 bytes a step kept for the exact ZMP RMS: 6.4 MB)."""
    from bipedrl.recording.columns import COL, PHASES
    from bipedrl.recording.writer import RunWriter

    rng = np.random.default_rng(1)
    batch = _synthetic_rows(250, rng)
    batch[:, COL["phase"]] = PHASES.index("stand")
    w = RunWriter(tmp_path, "", [], write_mcap=False, keep_steps=False)
    assert w._proc is not None
    pid = w._proc.pid
    dt, n = 0.001, 1600
    rss = []
    for i in range(n):
        b = batch.copy()
        b[:, COL["t"]] = (i * 250 + np.arange(250)) * dt
        w.rows(b)
        if i in (n // 8, n - 1):
            time.sleep(0.5)  # let the child take what is queued
            rss.append(_rss_mb(pid))
    w.close({"status": "completed", "wall_time_s": 1.0})
    assert w.summary is not None and w.summary["duration_s"] == pytest.approx(400.0)
    assert rss[1] - rss[0] < 16.0, rss


def test_a_run_without_a_learner_holds_one_batch_of_rows(monkeypatch, tmp_path: Path) -> None:
    """The control loop's side: without a learner the agent keeps the FLUSH rows not yet
    sent, not the episode (1.3 kB a step: 780 MB for a 600 s stand)."""
    from bipedrl.config import Config, ContactConfig
    from bipedrl.experiment import run as run_mod
    from bipedrl.experiment.loop import FLUSH

    shapes = []
    begin = run_mod.BipedAgent.begin

    def spy(self, ep, n):
        begin(self, ep, n)
        shapes.append((n, self.rows.shape[0]))

    monkeypatch.setattr(run_mod.BipedAgent, "begin", spy)
    cfg = Config(name="stand", duration=0.6, contact=ContactConfig(kind="footpad"))
    cfg.recording.progress = "off"
    cfg.recording.mcap = False
    s = run_mod.run(cfg.validate(), tmp_path, in_process_writer=True)
    assert s["status"] == "completed"
    assert shapes[-1] == (600, FLUSH)
    m = pd.read_csv(tmp_path / "metrics.csv")
    assert len(m) == 600 and np.allclose(np.diff(m["t"]), 0.001)  # every row, in order


# 6. progress on a terminal, quiet elsewhere --------------------------------------------------

def _on_a_terminal(args: list[str], cwd: Path, timeout: float = 240) -> tuple[int, str]:
    """Run ``python -m bipedrl args`` with a pseudo-terminal as stdout and stderr."""
    import pty
    import select

    master, slave = pty.openpty()
    p = subprocess.Popen([sys.executable, "-m", "bipedrl", *args], cwd=cwd, env=_env(),
                         stdin=subprocess.DEVNULL, stdout=slave, stderr=slave)
    os.close(slave)
    chunks = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 0.5)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        elif p.poll() is not None:
            break
    p.wait(timeout=30)
    os.close(master)
    return p.returncode, b"".join(chunks).decode(errors="replace")


def test_progress_on_a_terminal_and_none_in_a_pipe(tmp_path: Path) -> None:
    """A run shows simulated time and the real-time factor, a report its GIF frames, on a
    terminal; through a pipe neither prints a bar."""
    out = tmp_path / "run"
    rc, text = _on_a_terminal(["run", "experiment=stand", "duration=2.5",
                               f"hydra.run.dir={out}"], tmp_path)
    assert rc == 0, text[-2000:]
    assert "s simulated" in text and "× real time" in text, text[-2000:]
    rc, text = _on_a_terminal(["report", str(out)], tmp_path)
    assert rc == 0, text[-2000:]
    assert "animation.gif" in text and "frame" in text, text[-2000:]
    r = _bipedrl("report", str(out), cwd=tmp_path)
    assert r.returncode == 0
    assert "frame" not in r.stderr and "|" not in r.stderr, r.stderr


# 7. values that do not apply -----------------------------------------------------------------

SHORT_RUNS = textwrap.dedent("""
    import sys
    from bipedrl.config import Config, ContactConfig
    from bipedrl.experiment.run import run
    for n in (1, 2, 3):
        cfg = Config(name="stand", duration=n * 0.001, contact=ContactConfig(kind="footpad"))
        cfg.recording.progress = "off"
        s = run(cfg.validate(), f"{sys.argv[1]}/steps{n}")
        print("RUN", n, s["status"], s["loop_us_per_step"], flush=True)
""")


def test_loop_time_is_empty_under_three_steps_and_no_step_is_an_error(tmp_path: Path) -> None:
    """Seen: 27298 µs per step for a run of 1 step, and `completed` for a run of none."""
    r = subprocess.run([sys.executable, "-c", SHORT_RUNS, str(tmp_path)], env=_env(),
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-3000:]
    for n in (1, 2, 3):
        cell = (tmp_path / f"steps{n}" / "summary.csv").read_text().splitlines()[1]
        s = pd.read_csv(tmp_path / f"steps{n}" / "summary.csv").iloc[0]
        assert s["status"] == "completed"
        assert cell.endswith(",") == (n < 3), cell  # loop_us_per_step is the last column
        assert (n < 3) == pd.isna(s["loop_us_per_step"])
    r = _bipedrl("run", "experiment=stand", "duration=0.0005",
                 f"hydra.run.dir={tmp_path / 'none'}", cwd=tmp_path)
    assert r.returncode == 2
    lines = _lines(r.stderr)
    assert len(lines) == 1 and "no step would be simulated" in lines[0], lines
    assert not (tmp_path / "none").exists()


# 8.-9. reports -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def stand_folder(tmp_path_factory) -> Path:
    from bipedrl.config import Config, ContactConfig
    from bipedrl.experiment.run import run

    out = tmp_path_factory.mktemp("stand")
    cfg = Config(name="stand", duration=3.0, contact=ContactConfig(kind="footpad"))
    cfg.recording.progress = "off"
    run(cfg.validate(), out, in_process_writer=True)
    return out


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("figures", "report.md",
                                                            ".report-staging-*"))
    return dst


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_interrupting_a_report_in_its_animation_exits_130(tmp_path: Path,
                                                          stand_folder: Path) -> None:
    """Seen: exit 2, "could not be drawn (IndexError: list index out of range)": matplotlib's
    writer failed inside the interrupt. Ctrl-C once the figures before the animation are
    drawn: exit 130, "interrupted", the staging folder gone, no figures/ half written."""
    run = _copy(stand_folder, tmp_path / "run")
    p = subprocess.Popen([sys.executable, "-m", "bipedrl", "report", str(run)], env=_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    staged = None
    while time.monotonic() < deadline and p.poll() is None:
        staged = next(iter(run.glob(".report-staging-*/figures/zmp.png")), None)
        if staged is not None:
            break
        time.sleep(0.02)
    assert staged is not None, "the report never drew zmp.png"
    time.sleep(0.3)  # into the animation (a stand has no gait figures after zmp.png)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    # 130, or ended by the SIGINT itself after saying "interrupted" (seen 1 in 3 on a loaded
    # machine; the shell's $? is 130 for both)
    assert p.returncode in (130, -signal.SIGINT), err[-2000:]
    assert "interrupted" in err
    _no_traceback(err)
    assert not list(run.glob(".report-staging-*"))
    assert not (run / "figures").exists() and not (run / "report.md").exists()


def test_a_killed_reports_staging_is_removed_by_the_next_report(tmp_path: Path,
                                                               stand_folder: Path) -> None:
    """Seen: a SIGKILLed report left .report-staging-<pid>/ (with a 0-byte PNG) for ever."""
    run = _copy(stand_folder, tmp_path / "run")
    p = subprocess.Popen([sys.executable, "-m", "bipedrl", "report", str(run)], env=_env(),
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not list(run.glob(".report-staging-*/figures")):
        time.sleep(0.02)
    p.kill()
    p.wait(timeout=30)
    left = list(run.glob(".report-staging-*"))
    assert left, "the report was not killed while staging"
    alive = run / f".report-staging-{os.getpid()}"  # a live report's staging: kept
    shutil.copytree(left[0], alive, symlinks=True)
    r = _bipedrl("report", str(run), cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert list(run.glob(".report-staging-*")) == [alive]
    assert (run / "report.md").is_file() and (run / "figures" / "zmp.png").is_file()


def test_a_live_run_folder_is_reported_as_running(tmp_path: Path, stand_folder: Path) -> None:
    """Seen: "neither a run folder (summary.csv) nor a sweep" for a run still going."""
    run = _copy(stand_folder, tmp_path / "run")
    (run / "summary.csv").unlink()
    os.utime(run / "metrics.csv")
    r = _bipedrl("report", str(run), cwd=tmp_path)
    assert r.returncode == 2
    lines = _lines(r.stderr)
    assert len(lines) == 1 and "still running" in lines[0], lines
    for f in ("metrics.csv", "log.mcap", "bipedrl.log"):  # an hour later: stopped or killed
        if (run / f).exists():
            os.utime(run / f, (time.time() - 3600, time.time() - 3600))
    r = _bipedrl("report", str(run), cwd=tmp_path)
    assert r.returncode == 2 and "stopped before its end" in r.stderr, r.stderr


def test_a_summary_missing_a_column_warns(tmp_path: Path, stand_folder: Path) -> None:
    run = _copy(stand_folder, tmp_path / "run")
    s = pd.read_csv(run / "summary.csv").drop(columns=["min_zmp_margin"])
    s.to_csv(run / "summary.csv", index=False)
    r = _bipedrl("report", str(run), cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "min_zmp_margin" in r.stderr and "lacks" in r.stderr, r.stderr
    assert "lacks the column(s) min_zmp_margin" in (run / "report.md").read_text()


def test_an_override_error_keeps_its_hint(tmp_path: Path) -> None:
    """Seen: only the first line of Hydra's error (the caret and the hint lost)."""
    r = _bipedrl("run", f"hydra.run.dir={tmp_path}/ü", cwd=tmp_path)
    assert r.returncode == 2
    lines = _lines(r.stderr)
    assert len(lines) == 1, lines
    assert "'ü'" in lines[0] and "quote" in lines[0] and "hydra.cc" in lines[0], lines


def test_version_and_run_help(tmp_path: Path) -> None:
    from importlib import metadata

    r = _bipedrl("--version", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.strip() == f"bipedrl {metadata.version('bipedrl')}"
    r = _bipedrl("run", "--help", cwd=tmp_path)
    assert r.returncode == 0 and "--overwrite" in r.stdout and "--config-dir" in r.stdout
