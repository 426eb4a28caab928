"""Issue 15: what the console, the run folder and the report say — the status line, no
PyBullet banner, R̂/v/σ empty where no learner runs, toy_balance learning by default, the
figures and the animation of a gait run, the Foxglove layout and the README tables."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from bipedrl.config import Config

ROOT = Path(__file__).resolve().parents[1]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bipedrl", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=300)


def _last_line(text: str) -> str:
    return [ln for ln in text.splitlines() if ln.strip()][-1]


def test_console_last_line_and_no_banner(tmp_path: Path) -> None:
    out = tmp_path / "stand"
    r = _cli("run", "experiment=stand", "duration=0.1", f"hydra.run.dir={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "pybullet build time" not in r.stdout + r.stderr
    last = _last_line(r.stdout)
    s = pd.read_csv(out / "summary.csv").iloc[0]
    assert "status completed" in last and "no fall" in last
    assert f"ZMP error RMS x / y {1e3 * s['zmp_err_rms_x']:.1f} / " in last
    assert f"in Z1 {100 * s['safety_zone_fraction']:.1f} %" in last
    assert last.endswith(f"run folder {out}")


def test_nominal_prints_a_status_line(tmp_path: Path) -> None:
    out = tmp_path / "nominal"
    r = _cli("run", "experiment=nominal", f"hydra.run.dir={out}", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "status completed" in _last_line(r.stdout)
    assert (out / "steps.csv").is_file()  # a gait: one row per (nominal) touch-down


def test_status_line_of_a_fall() -> None:
    from bipedrl.recording.summary import status_line

    line = status_line({"status": "fell", "fell": True, "fall_time_s": 6.661,
                        "zmp_err_rms_x": 0.1028, "zmp_err_rms_y": math.nan,
                        "safety_zone_fraction": 0.69}, "runs/x")
    assert "status fell | fell at 6.661 s | ZMP error RMS x / y 102.8 / - mm | in Z1 69.0 %" \
        in line


def test_toy_balance_learns_by_default() -> None:
    from bipedrl.config import compose

    cfg = compose(["experiment=toy_balance"])
    assert cfg.controller.name == "tracking_rl"
    assert cfg.controller.compensator.kind == "garic"
    assert cfg.controller.compensator.garic.rule_base == "zero"


def test_learning_signals_only_where_a_learner_runs() -> None:
    from bipedrl.control.compensator.garic import GaricCompensator
    from bipedrl.control.compensator.pi import PICompensator
    from bipedrl.control.compensator.settings import GaricConfig
    from bipedrl.control.compensator.term import Compensator
    from bipedrl.control.hybrid import HybridController

    assert all(math.isnan(x) for x in HybridController(None).signals())  # type: ignore[arg-type]
    k = Config().controller.compensator
    pi = Compensator(PICompensator(k.pi, 0.001), "ankle", 0.02)
    garic = Compensator(GaricCompensator(GaricConfig()), "ankle", 0.02)
    for c in (pi, garic):
        c.R = 0.0  # as after a step that ran
        c.learner.step(np.zeros(2), np.zeros(2), 0.0)
    assert all(math.isnan(x) for x in pi.signals[1:])
    assert all(math.isfinite(x) for x in garic.signals)
    garic.R = math.nan  # P2 paused this step: the learner did not run
    assert all(math.isnan(x) for x in garic.signals[1:])


def _toy(kind: str) -> Config:
    c = Config(name="toy_balance", plant="toy", episodes=1, duration=0.3)
    c.contact.kind = "footpad"
    c.controller.name = {"none": "tracking", "pi": "tracking_pi", "garic": "tracking_rl"}[kind]
    c.controller.compensator.kind = kind
    c.recording.progress = "off"
    return c.validate()


@pytest.mark.parametrize("kind", ["none", "pi"])
def test_toy_without_a_learner_has_no_fig12(tmp_path: Path, kind: str) -> None:
    from bipedrl.experiment.toy import run_toy
    from bipedrl.report import make_report

    run_toy(_toy(kind), tmp_path, in_process_writer=True)
    T = pd.read_csv(tmp_path / "episode_first.csv")
    assert T["R_hat"].isna().all() and T["sigma"].isna().all() and T["v"].isna().all()
    L = pd.read_csv(tmp_path / "learning.csv")
    assert L["sigma_mean"].isna().all()
    names = {p.name for p in make_report(tmp_path)}
    assert not any(n.startswith("fig12") for n in names)


def test_toy_with_a_learner_has_fig12(tmp_path: Path) -> None:
    from bipedrl.experiment.toy import run_toy
    from bipedrl.report import make_report

    run_toy(_toy("garic"), tmp_path, in_process_writer=True)
    assert pd.read_csv(tmp_path / "episode_first.csv")["R_hat"].notna().all()
    assert "fig12_internal_reinforcement.png" in {p.name for p in make_report(tmp_path)}


@pytest.fixture(scope="module")
def gait_run(tmp_path_factory) -> Path:
    from bipedrl.config import compose
    from bipedrl.experiment.run import run

    out = tmp_path_factory.mktemp("gait")
    cfg = compose(["experiment=flat_halfstep", "controller=tracking", "duration=0.7"])
    cfg.recording.progress = "off"
    run(cfg.validate(), out, in_process_writer=True)
    return out


def test_gait_report_figures_and_animation(gait_run: Path) -> None:
    from PIL import Image

    from bipedrl.report import make_report

    names = {p.name for p in make_report(gait_run)}
    assert {"fig08_zmp_err_x.png", "fig09_zmp_err_y.png", "fig13_impact_force.png",
            "fig14_impact_zmp.png", "animation.gif", "anim_touchdown_01.png"} <= names
    assert not any(n.startswith("fig12") for n in names)  # tracking only: no learner
    with Image.open(gait_run / "figures" / "animation.gif") as gif:
        assert gif.n_frames >= 10  # 0.7 s at 20 frames per second
    md = (gait_run / "report.md").read_text()
    assert "figures/animation.gif" in md


def test_one_colour_per_controller() -> None:
    from bipedrl.config import group_options
    from bipedrl.report.style import CONTROLLER_COLOURS, controller_colour

    names = group_options("controller")
    assert set(names) <= set(CONTROLLER_COLOURS)  # every mix of conf/controller has its own
    assert len({controller_colour(n) for n in names}) == len(names)


def test_report_table_shows_rounding_noise_as_zero() -> None:
    from bipedrl.report.tables import _fmt

    assert _fmt(-5.722e-17) == "0" and _fmt(-0.0123) == "-0.0123" and _fmt(math.nan) == ""


def test_foxglove_layout_uses_recorded_topics() -> None:
    from bipedrl.recording.writer import TOPICS

    layout = json.loads((ROOT / "foxglove" / "bipedrl_layout.json").read_text())
    panels = layout["configById"]
    fields = {t.name: set(t.fields) | set(t.static or {}) for t in TOPICS}

    def ids(node) -> list[str]:
        return [node] if isinstance(node, str) else ids(node["first"]) + ids(node["second"])

    assert set(ids(layout["layout"])) == set(panels)
    (three_d,) = [p for k, p in panels.items() if k.startswith("3D!")]
    assert three_d["followTf"] == "world"
    paths = [p["value"] for k, cfg in panels.items() if k.startswith("Plot!")
             for p in cfg["paths"]]
    assert paths
    for path in paths:
        topic, field = path.split(".", 1)
        assert field.split("[")[0] in fields[topic], path
    assert "foxglove/bipedrl_layout.json" in (ROOT / "docs" / "outputs.md").read_text()


def test_outputs_steps_table_is_current() -> None:
    from bipedrl.recording.columns import markdown_table
    from bipedrl.recording.steps import STEP_DOC

    assert markdown_table(STEP_DOC) in (ROOT / "docs" / "outputs.md").read_text()


def test_z1_bounds_of_a_hand_made_foot() -> None:
    from bipedrl.report.phases import z1_error_bounds

    # the left foot alone: x in [0, 0.25], y in [0, 0.10]; Z1 25 mm inside; 0_zmp (0.10, 0.05)
    row = {"fz_left": 700.0, "fz_right": 0.0, "zmp0_x": 0.10, "zmp0_y": 0.05}
    for side, (x0, y0) in (("left", (0.0, 0.0)), ("right", (0.0, -0.3))):
        for k, (dx, dy) in enumerate([(0.25, 0.10), (0.25, 0.0), (0.0, 0.10), (0.0, 0.0)], 1):
            row[f"corner_x_{side}_{k}"], row[f"corner_y_{side}_{k}"] = x0 + dx, y0 + dy
    m = pd.DataFrame([row] * 3)
    np.testing.assert_allclose(z1_error_bounds(m, 0.025, "x", every=1), [[-0.075, 0.125]] * 3)
    np.testing.assert_allclose(z1_error_bounds(m, 0.025, "y", every=1), [[-0.025, 0.025]] * 3)


def test_legends_sit_outside_the_data(gait_run: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import bipedrl.report.figures as F
    import bipedrl.report.impact as I
    from bipedrl.report.impact import RunCurves

    seen: list[int] = []

    def check(fig, path, dpi=100):
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        for ax in fig.axes:
            leg = ax.get_legend()
            if leg is not None:
                a, b = ax.get_window_extent(r), leg.get_window_extent(r)
                assert b.x0 >= a.x1 - 1 or b.y1 <= a.y0 + 1, f"{path.name}: legend over the data"
                seen.append(1)
        for leg in fig.legends:
            b = leg.get_window_extent(r)
            assert all(b.x0 >= ax.get_window_extent(r).x1 - 1 for ax in fig.axes), path.name
            seen.append(1)
        return path

    monkeypatch.setattr(F, "save_figure", check)
    monkeypatch.setattr(I, "save_figure", check)
    m = pd.read_csv(gait_run / "metrics.csv")
    runs = [RunCurves("a", "tracking", m), RunCurves("b", "hybrid", m)]
    F.zmp_error_figure(runs, "x", gait_run / "f8.png", 8)
    I.impact_figures(runs, gait_run)
    assert len(seen) >= 4
