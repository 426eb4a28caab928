"""The runner: CLI errors, run folders, MCAP contract, interruption, determinism, packaging."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from reference_kernels import read_config_yaml

from bipedrl.config import Config
from bipedrl.experiment.run import run
from bipedrl.recording.columns import METRIC_COLUMNS, SUMMARY_COLUMNS, TIMING_COLUMNS
from bipedrl.recording.reader import read_topic, topics
from bipedrl.sim.footpad import ContactConfig

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bipedrl", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout)


@pytest.mark.parametrize(("override", "needle"), [
    ("controller.kpp=1", "kpp"),
    ("seed=abc", "seed"),
    ("experiment=nope", "experiment=nope"),
    ("contact.kind=soft", "contact.kind"),
    ("controller.observer_tau=-1", "observer_tau"),
    ("controller.observer_tau=0.05", "observer_tau"),  # stand's P1 is the PD, not eq. 3
    ("controller.observer_rows=base", "observer_rows"),
])
def test_bad_overrides_stop_before_running(tmp_path: Path, override: str, needle: str) -> None:
    r = _cli("run", "experiment=stand", override, cwd=tmp_path)
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr  # one line, naming the key
    assert needle in lines[0]
    assert not (tmp_path / "runs").exists()  # nothing ran


def test_unknown_option_lists_the_choices(tmp_path: Path) -> None:
    r = _cli("run", "experiment=nope", cwd=tmp_path)
    assert "stand" in r.stderr and "flat_halfstep" in r.stderr


def test_help_lists_subcommands(tmp_path: Path) -> None:
    r = _cli("--help", cwd=tmp_path)
    assert r.returncode == 0
    for cmd in ("run", "report", "bench"):
        assert cmd in r.stdout


def test_stand_run_folder_and_contract(tmp_path: Path) -> None:
    r = _cli("run", "experiment=stand", "duration=0.5", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    (folder,) = list((tmp_path / "runs" / "stand").iterdir())
    for name in ("log.mcap", "metrics.csv", "summary.csv", ".hydra/config.yaml", "bipedrl.log"):
        assert (folder / name).is_file(), name
    m = pd.read_csv(folder / "metrics.csv")
    assert list(m.columns) == METRIC_COLUMNS
    assert len(m) == 500
    s = pd.read_csv(folder / "summary.csv")
    assert list(s.columns) == SUMMARY_COLUMNS
    assert s.loc[0, "status"] == "completed" and not s.loc[0, "fell"]
    assert s.loc[0, "robot_mass_kg"] == pytest.approx(78.66)
    assert np.isnan(s.loc[0, "impact_peak_fz"])  # does not apply: empty, not invented
    kinds = topics(folder / "log.mcap")
    assert kinds["/tf"] == "foxglove.FrameTransforms"
    assert kinds["/scene"] == "foxglove.SceneUpdate"
    for t in ("/joint_states", "/sole_forces", "/zmp", "/torques"):
        assert t in kinds
    js = read_topic(folder / "log.mcap", "/joint_states")
    assert len(js) == 500
    np.testing.assert_allclose(js["position_3"].to_numpy(), m["q_left_knee"].to_numpy(),
                               rtol=1e-6, atol=1e-9)
    tf = read_topic(folder / "log.mcap", "/tf")
    assert len(tf) == 50  # every 10 ms
    assert "name: stand" in read_config_yaml(folder / "log.mcap")


def test_multirun_writes_one_folder_per_job(tmp_path: Path) -> None:
    r = _cli("run", "-m", "experiment=stand", "duration=0.2", "seed=0,1", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    jobs = sorted(p for p in next((tmp_path / "runs" / "multirun").iterdir()).iterdir()
                  if p.is_dir())
    assert [p.name for p in jobs] == ["0_duration=0.2,seed=0", "1_duration=0.2,seed=1"]
    for j in jobs:
        assert (j / "summary.csv").is_file() and (j / "log.mcap").is_file()


def _cfg(**kw) -> Config:
    cfg = Config(name="stand", duration=0.6, contact=ContactConfig(kind="footpad"), **kw)
    cfg.recording.progress = "off"
    return cfg.validate()


def test_same_seed_same_summary(tmp_path: Path) -> None:
    a = run(_cfg(seed=3), tmp_path / "a")
    b = run(_cfg(seed=3), tmp_path / "b")
    for k in SUMMARY_COLUMNS:
        if k in TIMING_COLUMNS:
            continue
        va, vb = a[k], b[k]
        assert (va == vb) or (pd.isna(va) and pd.isna(vb)), k
    ma = pd.read_csv(tmp_path / "a" / "metrics.csv")
    mb = pd.read_csv(tmp_path / "b" / "metrics.csv")
    pd.testing.assert_frame_equal(ma, mb)


def test_killed_run_leaves_readable_log(tmp_path: Path) -> None:
    """SIGINT mid-run: status interrupted, every recorded step in metrics.csv and log.mcap."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen([sys.executable, "-m", "bipedrl", "run", "experiment=stand",
                          "duration=60"], cwd=tmp_path, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 60
    folder = None
    while time.time() < deadline:
        runs = list((tmp_path / "runs" / "stand").glob("*/metrics.csv"))
        if runs and runs[0].stat().st_size > 200_000:
            folder = runs[0].parent
            break
        time.sleep(0.2)
    assert folder is not None, "the run did not start"
    p.send_signal(signal.SIGINT)
    out = p.communicate(timeout=60)[0]
    s = pd.read_csv(folder / "summary.csv")
    assert s.loc[0, "status"] == "interrupted", out[-3000:]
    m = pd.read_csv(folder / "metrics.csv")
    assert 0.2 < s.loc[0, "duration_s"] < 60
    assert len(m) == round(s.loc[0, "duration_s"] / 0.001)
    zmp = read_topic(folder / "log.mcap", "/zmp")
    assert len(zmp) == len(m)


def _wrapped_interrupt() -> SystemError:
    """What a Ctrl-C inside a compiled kernel's Python callback looks like."""
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ki:
            raise SystemError("returned a result with an exception set") from ki
    except SystemError as e:
        return e


def test_interrupt_inside_sees_a_wrapped_ctrl_c() -> None:
    from bipedrl.interrupts import interrupt_inside

    assert interrupt_inside(KeyboardInterrupt())
    assert interrupt_inside(_wrapped_interrupt())
    assert not interrupt_inside(ValueError("x"))
    assert not interrupt_inside(SystemError("no cause"))


def _stand_config(seconds: float) -> Config:
    cfg = Config(name="stand", duration=seconds)
    cfg.recording.progress = "off"
    return cfg.validate()


def test_ctrl_c_in_a_kernel_callback_is_an_interruption(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Seen in CI: SIGINT inside Numba's boxing callback surfaced as SystemError and the run
    was marked ``error``; it is an interruption, and every step before it is recorded."""
    import bipedrl.experiment.run as ex

    real, calls = ex._record_step, {"n": 0}

    def record(*a):
        calls["n"] += 1
        if calls["n"] == 300:
            raise _wrapped_interrupt()
        return real(*a)

    monkeypatch.setattr(ex, "_record_step", record)
    s = run(_stand_config(1.0), tmp_path)
    assert s["status"] == "interrupted"
    assert s["duration_s"] == pytest.approx(0.299)
    assert 0 < s["loop_us_per_step"] < 1e5  # the loop time of the steps that ran
    assert len(pd.read_csv(tmp_path / "metrics.csv")) == 299
    assert len(read_topic(tmp_path / "log.mcap", "/zmp")) == 299


def test_ctrl_c_while_a_batch_is_sent_records_it_once(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """Seen in CI: a SIGINT that arrived while a batch went to the writer sent it twice."""
    import bipedrl.experiment.run as ex

    real, calls = ex.RunWriter.rows, {"n": 0}

    def rows(self, batch):
        real(self, batch)
        calls["n"] += 1
        if calls["n"] == 2:  # a real signal, right after the second batch was handed over
            os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(ex.RunWriter, "rows", rows)
    s = run(_stand_config(2.0), tmp_path)
    assert s["status"] == "interrupted"
    m = pd.read_csv(tmp_path / "metrics.csv")
    assert len(m) == round(s["duration_s"] / 0.001) == m["t"].nunique()
    assert np.all(np.diff(m["t"]) > 0)


def test_ctrl_c_during_set_up_still_writes_a_summary(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import bipedrl.experiment.run as ex

    def build(*a):
        raise KeyboardInterrupt

    monkeypatch.setattr(ex, "build", build)
    s = run(_stand_config(1.0), tmp_path)
    assert s["status"] == "interrupted" and s["duration_s"] == 0.0
    assert list(pd.read_csv(tmp_path / "summary.csv").columns) == SUMMARY_COLUMNS


def test_packaging_lists_every_package() -> None:
    """pyproject's explicit package list (needed to ship conf/ as bipedrl.conf) is complete."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    found = {".".join(p.relative_to(ROOT).parent.parts)
             for p in (ROOT / "bipedrl").rglob("__init__.py")}
    assert found | {"bipedrl.conf"} == listed


def test_wheel_install_finds_its_configs(tmp_path: Path) -> None:
    """A plain wheel (no checkout around it) ships conf/ as bipedrl/conf and runs from any
    working directory."""
    whl = tmp_path / "whl"
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps",
                    "--no-build-isolation", "-q", "-w", str(whl)], check=True, timeout=300)
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                    str(target), *map(str, whl.glob("*.whl"))], check=True, timeout=300)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = dict(os.environ, PYTHONPATH=str(target))
    r = subprocess.run([sys.executable, "-c", "import bipedrl.config as c; print(c.conf_dir())"],
                       cwd=work, env=env, capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == str(target / "bipedrl" / "conf"), r.stderr
    r = subprocess.run([sys.executable, "-m", "bipedrl", "run", "experiment=stand",
                        "duration=0.1"], cwd=work, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert list((work / "runs" / "stand").glob("*/summary.csv"))


def test_recorded_com_and_tf_match_the_plant(tmp_path: Path) -> None:
    """The writer derives com_* and /tf from the recorded base pose and joints with the plant's
    URDF (Pinocchio); they equal PyBullet's own link states of the same state."""
    from bipedrl.experiment.build import build

    cfg = _cfg()
    b = build(cfg, tmp_path / "b")
    b.plant.reset(b.init, pivot=b.pivot, sink=b.sink, tilt=b.tilt)  # type: ignore[attr-defined]
    com0 = b.plant.com()
    names, P, _ = b.plant.link_frames()
    b.plant.close()
    run(cfg, tmp_path / "r")
    m = pd.read_csv(tmp_path / "r" / "metrics.csv")
    np.testing.assert_allclose(m[["com_x", "com_y", "com_z"]].iloc[0], com0, atol=1e-9)
    tf = read_topic(tmp_path / "r" / "log.mcap", "/tf").iloc[0]["transforms"]
    got = {f["child_frame_id"]: [f["translation"][c] for c in "xyz"] for f in tf}
    for name, p in zip(names, P, strict=True):  # rtol 1e-7; /tf has 9 digits (%.9g)
        np.testing.assert_allclose(got[name], p, atol=1e-9, err_msg=name)


def test_outputs_column_tables_are_current() -> None:
    """docs/outputs.md's column tables are the ones columns.py generates."""
    from bipedrl.recording.columns import METRIC_DOC, SUMMARY_DOC, markdown_table

    doc = (ROOT / "docs" / "outputs.md").read_text()
    assert markdown_table(METRIC_DOC) in doc
    assert markdown_table(SUMMARY_DOC) in doc


def test_a_single_run_composes_its_config_once(tmp_path: Path, monkeypatch) -> None:
    """A plain single run is composed once (issue 26: start-up): Hydra's run takes the
    composition the override check made, and writes the same .hydra files as with its own
    composition (``--config-name config``, a flag: the run composes again)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    from bipedrl.cli import main

    calls: list[list[str]] = []
    real = ConfigLoaderImpl.load_configuration

    def counted(self, config_name, overrides, *args, **kwargs):  # noqa: ANN001
        calls.append(list(overrides))
        return real(self, config_name, overrides, *args, **kwargs)

    monkeypatch.setattr(ConfigLoaderImpl, "load_configuration", counted)
    monkeypatch.setattr(sys, "argv", list(sys.argv))
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "run"
    args = ["hydra.job.chdir=false", "experiment=stand", "duration=0.01", "seed=3",
            f"hydra.run.dir={out}", "hydra.verbose=false"]
    files, counts = [], []
    for flags in ([], ["--config-name", "config"]):
        calls.clear()
        assert main(["run", *flags, *args, "--overwrite"]) == 0
        counts.append(len(calls))
        files.append({n: (out / ".hydra" / n).read_text()
                      for n in ("config.yaml", "hydra.yaml", "overrides.yaml")})
    assert counts == [1, 2]
    assert files[0] == files[1]
    assert f"hydra.run.dir='{out}'" in files[0]["hydra.yaml"]
