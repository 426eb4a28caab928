"""The engine comparison (bipedrl.report.engines) and bipedrl paper's --keep, on run folders
written here: known differences are found, equal runs differ by nothing."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from bipedrl.paper import PARTS, finished
from bipedrl.report.engines import compare_runs, compare_sweeps, runs_markdown, sweeps_markdown


def _run(d: Path, *, status="completed", fall=math.nan, rms=(0.02, 0.01), td=(0.75, 1.5),
         dz=0.0, gx=0.0, gy=0.0, seed=0) -> Path:
    d.mkdir(parents=True)
    (d / ".hydra").mkdir()
    pd.DataFrame([{"status": status, "fall_time_s": fall, "zmp_err_rms_x": rms[0],
                   "zmp_err_rms_y": rms[1], "slope_x_deg": gx, "slope_y_deg": gy,
                   "seed": seed, "wall_time_s": 2.0}]).to_csv(d / "summary.csv", index=False)
    pd.DataFrame({"foot": ["right", "left"][:len(td)], "t_touchdown_s": list(td)}).to_csv(
        d / "steps.csv", index=False)
    t = np.arange(100) * 1e-3
    pd.DataFrame({"t": t, "zmp_x": 0.1 * t, "zmp_y": 0.0 * t, "com_x": t, "com_y": 0 * t,
                  "com_z": 0.8 + dz + 0 * t, "fz_left": 300 + 0 * t,
                  "fz_right": 400 + 0 * t}).to_csv(d / "metrics.csv", index=False)
    return d


def test_equal_runs_differ_by_nothing(tmp_path: Path) -> None:
    a, b = _run(tmp_path / "a"), _run(tmp_path / "b")
    c = compare_runs(a, b)
    assert c["touchdowns_matched"] == 2 and c["touchdown_max_diff_s"] == 0.0
    assert c["zmp_max_diff_m"] == c["com_max_diff_m"] == c["fz_max_diff_N"] == 0.0
    assert "+0.00 % / +0.00 %" in runs_markdown([("x", a, b)])


def test_known_differences_are_found(tmp_path: Path) -> None:
    a = _run(tmp_path / "a")
    b = _run(tmp_path / "b", rms=(0.022, 0.01), td=(0.754, 1.6), dz=0.002)
    c = compare_runs(a, b)
    # the second touch-down is 100 ms off: not matched; the first 4 ms
    assert c["touchdowns_matched"] == 1
    assert math.isclose(float(c["touchdown_max_diff_s"]), 0.004, abs_tol=1e-12)
    assert math.isclose(float(c["com_max_diff_m"]), 0.002, rel_tol=1e-9)
    assert "+10.00 %" in runs_markdown([("x", a, b)])


def test_sweeps_matched_by_cell_and_seed(tmp_path: Path) -> None:
    for i, (gx, seed) in enumerate([(0.0, 0), (5.0, 0), (5.0, 1)]):
        _run(tmp_path / "A" / f"{i}", gx=gx, seed=seed,
             **({"status": "fell", "fall": 4.9} if gx == 5.0 else {}))
        # on B the (5°, seed 1) job stands and the jobs are listed in another order
        fell_b = gx == 5.0 and seed == 0
        _run(tmp_path / "B" / f"{2 - i}", gx=gx, seed=seed,
             **({"status": "fell", "fall": 4.95} if fell_b else {}))
    c = compare_sweeps(tmp_path / "A", tmp_path / "B")
    assert c.matched == 3 and c.fell_a == 2 and c.fell_b == 1
    assert list(c.differ.index) == [(5.0, 0.0, 1)]
    assert math.isclose(c.fall_dt_max_s, 0.05, abs_tol=1e-9)
    text = sweeps_markdown(tmp_path / "A", tmp_path / "B")
    assert "differs in 1" in text and "| 5 | 0 | 1 | fell at 4.90 s | stands |" in text
    assert c.wall_a_s == c.wall_b_s == 6.0 and "(1.00×;" in text


def test_keep_reuses_only_finished_parts(tmp_path: Path) -> None:
    part = next(p for p in PARTS if p.name == "headline")
    assert not finished(part, tmp_path)  # nothing there
    _run(tmp_path / "headline" / "0")
    assert finished(part, tmp_path)
    (tmp_path / "headline" / "1" / ".hydra").mkdir(parents=True)  # launched, no summary yet
    assert not finished(part, tmp_path)
    _run(tmp_path / "headline2" / "0", status="running")
    from bipedrl.paper import Part

    assert not finished(Part("headline2", (), True), tmp_path)


def test_curves_part_tables_each_algorithm_over_its_seeds(tmp_path: Path) -> None:
    """The ``curves`` part: train folders (summary.csv without a status, written at the end)
    count as finished; the table gives per algorithm the mean ± std over seeds."""
    from bipedrl.paper import curves_table

    part = next(p for p in PARTS if p.name == "curves")
    assert part.command == "train" and part.sweep
    for i, (algo, errs, fell) in enumerate((("ppo", [0.02, 0.018], [0, 0]),
                                            ("ppo", [0.02, 0.016], [0, 0]),
                                            ("garic", [0.02, 0.1], [0, 1]))):
        d = tmp_path / "curves" / str(i)
        (d / ".hydra").mkdir(parents=True)
        pd.DataFrame({"env_steps": [0, 5000], "return_mean": [100.0, 200.0 + 100 * i],
                      "zmp_err_rms": errs, "fell_fraction": fell}).to_csv(
            d / "learning.csv", index=False)
        pd.DataFrame([{"experiment": "train_residual", "algo": algo, "seed": i}]).to_csv(
            d / "summary.csv", index=False)
    assert finished(part, tmp_path)
    rows = curves_table(tmp_path / "curves").splitlines()
    garic, ppo = rows[2], rows[3]
    assert garic.startswith("| `garic` | 1 |") and "100.0 ± 0.0 | 0 ± 0 % → 100 ± 0 %" in garic
    assert ppo.startswith("| `ppo` | 2 |") and "| 17.0 ± 1.0 |" in ppo  # the end: 18 and 16 mm
    assert "| 100 ± 0 → 250 ± 50 |" in ppo  # the return: 100 → 200 and 300


def test_kept_part_names_the_commit_it_was_made_at(tmp_path: Path) -> None:
    """``bipedrl paper --keep`` says at which commit each reused part was made: the stamp
    run_part leaves in the part's folder, or that none was recorded."""
    from bipedrl.paper import STAMP_FILE, part_commit, results_markdown

    old, new = tmp_path / "old", tmp_path / "new"
    old.mkdir()
    new.mkdir()
    (new / STAMP_FILE).write_text("abc1234\n")
    assert part_commit(old) == "an unrecorded commit"
    assert part_commit(new) == "abc1234"
    text = results_markdown({}, "def5678", "bipedrl paper --keep", "", 1.0,
                            kept=(("curves", part_commit(new)), ("learn", part_commit(old))))
    assert "`curves` (made at `abc1234`)" in text
    assert "`learn` (made at `an unrecorded commit`)" in text


def test_robustness_cells_count_stands_and_forces_in_body_weights(tmp_path: Path) -> None:
    """The ``pushes`` / ``model`` / ``payloads`` parts' table: a cell per push (or model error,
    payload), a column per mix (the observer named when on); a walk that stands gives its
    largest summed sole force and strike in m·g, a fall its time, and the totals count both."""
    import yaml

    from bipedrl.paper import cells_table

    m, g = 78.66, 9.81
    push = "disturbance.impulses=[{step:3,phase:0.25,impulse:[-20,0,0],point:[0,0,0.3]}]"
    jobs = ((push, "0", "completed", 2.0 * m * g, 1.0 * m * g),
            (push, "0.05", "fell", 4.0 * m * g, 3.0 * m * g),
            ("robot.model_error={legs:{mass:0.8}}", "0", "completed", m * g, 0.5 * m * g))
    for i, (cell, tau, status, fz, peak) in enumerate(jobs):
        d = _run(tmp_path / "sweep" / str(i), status=status, fall=7.5 if status == "fell"
                 else math.nan)
        s = pd.read_csv(d / "summary.csv").assign(controller="hybrid", robot_mass_kg=m)
        s.to_csv(d / "summary.csv", index=False)
        mt = pd.read_csv(d / "metrics.csv").assign(fz_left=fz / 2, fz_right=fz / 2)
        mt.to_csv(d / "metrics.csv", index=False)
        pd.DataFrame({"peak_fz": [peak / 2, peak]}).to_csv(d / "steps.csv", index=False)
        (d / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(
            ["controller=hybrid", cell, f"controller.observer_tau={tau}", "seed=0"]))
    rows = cells_table(tmp_path / "sweep").splitlines()
    assert rows[0] == "| cell | `hybrid` | `hybrid + observer (0.05 s)` |"
    assert rows[2] == "| legs model ×0.8 | 1/1; ΣF 1.00, strike 0.50 m·g | 0/0 |"
    assert rows[3] == "| −x 20 N·s at 0.25 | 1/1; ΣF 2.00, strike 1.00 m·g | 0/1 (fell 7.50 s) |"
    assert rows[-1] == "| **stand** | **2/2** | **0/1** |"


def test_a_cells_mix_names_the_pieces_its_overrides_turn_on(tmp_path: Path) -> None:
    """The robustness tables' columns: the controller, with the observer and the legs' yield
    named where the job's overrides turn them on (off by an override: not named)."""
    import yaml

    from bipedrl.paper import _cell

    cell = "robot.model_error={trunk:{mass:1.2}}"
    seen = {}
    for tau in ("0", "0.05"):
        for c in ("0", "2500"):
            d = tmp_path / f"{tau}_{c}" / ".hydra"
            d.mkdir(parents=True)
            (d / "overrides.yaml").write_text(yaml.safe_dump(
                ["controller=hybrid", cell, f"controller.observer_tau={tau}",
                 f"controller.stabilizer.leg_damper={c}"]))
            seen[(tau, c)] = _cell(d.parent, pd.Series({"controller": "hybrid"}))
    assert seen[("0", "0")] == ("trunk model ×1.2", "hybrid")
    assert seen[("0", "2500")] == ("trunk model ×1.2", "hybrid + legs' yield")
    assert seen[("0.05", "0")] == ("trunk model ×1.2", "hybrid + observer (0.05 s)")
    assert seen[("0.05", "2500")] == ("trunk model ×1.2",
                                      "hybrid + observer (0.05 s) + legs' yield")
