"""``bipedrl report`` on real run folders: a short stand run, the nominal half-step, a sweep
folder, and a folder that is neither."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bipedrl.config import Config
from bipedrl.experiment.nominal import run_nominal
from bipedrl.experiment.run import run
from bipedrl.gait.config import GaitConfig
from bipedrl.report import make_report
from bipedrl.sim.footpad import ContactConfig


def nominal_config() -> Config:
    cfg = Config(name="nominal", plant="none", duration=0.0, gait=GaitConfig(kind="halfstep"))
    cfg.recording.progress = "off"
    return cfg.validate()


@pytest.fixture(scope="module")
def stand_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("stand")
    cfg = Config(name="stand", duration=0.3, contact=ContactConfig(kind="footpad"),
                 gait=GaitConfig(kind="stand"))
    cfg.recording.progress = "off"
    run(cfg.validate(), out, in_process_writer=True)
    return out


@pytest.fixture(scope="module")
def nominal_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("nominal")
    run_nominal(nominal_config(), out)
    return out


def _names(paths: list[Path]) -> set[str]:
    return {p.name for p in paths}


def test_stand_run_report(stand_run):
    paths = make_report(stand_run)
    assert {"joints.png", "sole_forces.png", "zmp.png", "report.md"} <= _names(paths)
    assert not any(n.startswith("fig08") for n in _names(paths))  # no gait: no Fig. 8
    assert all(p.is_file() and (p.suffix != ".png" or p.stat().st_size > 5000) for p in paths)
    md = (stand_run / "report.md").read_text()
    assert "| stand |" in md or "stand" in md
    assert "figures/zmp.png" in md


def test_nominal_report(nominal_run):
    paths = make_report(nominal_run)
    names = _names(paths)
    assert {"fig06_stick.png", "fig07_nominal.png", "zmp_topview.png", "report.md"} <= names
    assert (nominal_run / "figures" / "fig06_stick.gif").is_file()
    md = (nominal_run / "report.md").read_text()
    assert "figures/fig06_stick.png" in md and "step_length_m" in md


def test_sweep_report(tmp_path, stand_run, nominal_run):
    sweep = tmp_path / "multirun"
    shutil.copytree(stand_run, sweep / "0_seed=0", ignore=shutil.ignore_patterns("figures"))
    shutil.copytree(stand_run, sweep / "1_seed=1", ignore=shutil.ignore_patterns("figures"))
    paths = make_report(sweep)
    assert {"fig08_zmp_err_x.png", "fig09_zmp_err_y.png", "report.md"} <= _names(paths)
    md = (sweep / "report.md").read_text()
    assert "±" in md  # two runs of one experiment/controller: mean ± std


def test_not_a_run_folder(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError):
        make_report(tmp_path / "empty")
