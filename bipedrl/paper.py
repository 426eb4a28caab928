"""``bipedrl paper``: the runs behind ``docs/results.md`` and the README's figures, made by one
command (``nox -s paper`` calls it).

It runs every experiment the results need (each through ``bipedrl run``, in a child process,
into ``<runs>/<part>``), reports them with :func:`bipedrl.report.make_report`, copies the
figures the README shows to ``docs/figures/``, writes ``docs/results.md`` (every number read
from the run folders it just made, stamped with the git commit and the command) and the
README's results table between its ``<!-- paper:table -->`` markers. Nothing in those files is
typed by hand. ``docs/removed.md`` (one line per alternative removed from the code), where it
exists, is spliced in under "Tried and removed".

The parts (each a run or a sweep; ``--only`` picks some, ``--sweep`` reuses a finished
``robust_slopes`` sweep under ``hybrid`` instead of running its 105 walks):

* ``headline`` — the slope half-step (``slope_3deg``) under ``tracking`` and ``hybrid``: Fig. 8 / 9;
* ``walks`` — ``flat_walk`` and ``slope_walk`` under ``tracking``, ``tracking_pi`` and ``hybrid``:
  the comparison table, and the slope walk's stick figure;
* ``learn`` — ``slope_ssp_learn`` (GARIC from zero rules, 40 episodes): the learning curve;
* ``slopes`` — ``robust_slopes`` under ``hybrid`` (γ1 × γ2 × 3 seeds): the survival map;
* ``residual`` — ``slope_walk`` under ``hybrid_residual`` (the shipped policy trained with
  stable-baselines3, ``bipedrl/policies/``), beside ``walks``' ``hybrid``;
* ``engines`` — ``slope_3deg``, ``flat_walk`` and ``slope_walk`` under ``tracking`` and ``hybrid``
  on MuJoCo (``sim=mujoco``), set beside the same runs of ``headline`` and ``walks`` on PyBullet;
* ``slopes_mujoco`` — ``robust_slopes`` under ``hybrid`` on MuJoCo, matched job by job with
  ``slopes``;
* ``model``, ``payloads``, ``pushes`` — the flat walk under ``hybrid`` with P1's model-error
  observer (``controller.observer_tau`` 0 / 0.05) and the legs' yield
  (``controller.stabilizer.leg_damper`` 0 / 2500) each off and on (both on: ``hybrid`` as
  shipped; the capture step on in all four):
  each link group's model 20 % light and heavy and 10 / 15 kg on the trunk, with 5 N of sensor
  noise, seeds 0–2 (``robust_model``, ``robust_payload``), and 20 N·s sagittal / 10 N·s lateral
  pushes of both signs in the 4th single support (``robust_push_signs``): stands, fall times,
  the largest summed sole force and landing strike in body weights (issue 27, items 3–5);
* ``curves`` — ``bipedrl train`` of a PPO residual and of GARIC (``algo=garic``: the paper's
  learner) on the same env episodes, seeds 0–2, 30,000 env steps each: the learning curves
  on one plot.

``--keep`` reuses the parts already finished in the runs folder (every job with its
summary.csv) instead of running them again, and says so in results.md.
"""

from __future__ import annotations

import argparse
import math
import re
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd


@dataclass(frozen=True)
class Part:
    """One run or sweep of the results: ``name`` is its folder under the runs folder."""

    name: str
    overrides: tuple[str, ...]
    sweep: bool
    command: str = "run"
    """The bipedrl command that makes it (``run`` or ``train``)."""


CURVE_STEPS = 30_000
"""Env steps of each training of the ``curves`` part (50 Hz: 600 s of walking; the 60,000 of
the issue-28 measurement take twice as long and stayed as flat, CHANGELOG)."""
CURVE_EVAL = (6_000, 8)
"""The ``curves`` part's evaluations: every so many env steps, so many fixed draws each."""

MODEL_ERRORS = ",".join(f"{{{g}:{{mass:{f}}}}}" for g in ("trunk", "legs", "arms")
                        for f in (0.8, 1.2))
"""The ``model`` part's cells: each link group's mass in the controller's model ×0.8 and ×1.2."""

PARTS = (
    Part("headline", ("experiment=slope_3deg", "controller=tracking,hybrid"), True),
    Part("walks", ("experiment=flat_walk,slope_walk", "controller=tracking,tracking_pi,hybrid",
                   "hydra/launcher=joblib"), True),
    Part("learn", ("experiment=slope_ssp_learn",), False),
    Part("slopes", ("experiment=robust_slopes", "controller=hybrid", "hydra/launcher=joblib"),
         True),
    Part("residual", ("experiment=slope_walk", "controller=hybrid_residual"), False),
    Part("engines", ("experiment=slope_3deg,flat_walk,slope_walk", "controller=tracking,hybrid",
                     "sim=mujoco", "hydra/launcher=joblib"), True),
    Part("slopes_mujoco", ("experiment=robust_slopes", "controller=hybrid", "sim=mujoco",
                           "hydra/launcher=joblib"), True),
    Part("model", ("experiment=robust_model", "controller=hybrid", "contact.sensor_noise=5",
                   "controller.observer_tau=0,0.05", "controller.stabilizer.leg_damper=0,2500",
                   f"robot.model_error={MODEL_ERRORS}",
                   "seed=0,1,2", "recording.mcap=false", "hydra/launcher=joblib"), True),
    Part("payloads", ("experiment=robust_payload", "controller=hybrid",
                      "controller.observer_tau=0,0.05", "controller.stabilizer.leg_damper=0,2500",
                      "recording.mcap=false",
                      "hydra/launcher=joblib"), True),
    Part("pushes", ("experiment=robust_push_signs", "controller=hybrid",
                    "controller.observer_tau=0,0.05", "controller.stabilizer.leg_damper=0,2500",
                    "recording.mcap=false",
                    "hydra/launcher=joblib"), True),
    Part("curves", ("experiment=train_residual", "algo=ppo,garic", "seed=0,1,2",
                    f"train.total_steps={CURVE_STEPS}", f"train.eval_every={CURVE_EVAL[0]}",
                    f"train.eval_episodes={CURVE_EVAL[1]}", "train.checkpoint_every=0",
                    "train.progress=false",
                    "hydra/launcher=joblib"), True, "train"),
)
ENGINE_RUNS = (("headline", "slope_3deg", "tracking"), ("headline", "slope_3deg", "hybrid"),
               ("walks", "flat_walk", "tracking"), ("walks", "flat_walk", "hybrid"),
               ("walks", "slope_walk", "tracking"), ("walks", "slope_walk", "hybrid"))
"""The PyBullet runs (part, experiment, controller) the ``engines`` part repeats on MuJoCo."""
FIGURES = (  # (part, job whose figure it is or "" for the part's folder, figure, name in docs)
    ("headline", "", "fig08_zmp_err_x.png", "fig08_slope_3deg.png"),
    ("headline", "", "fig09_zmp_err_y.png", "fig09_slope_3deg.png"),
    ("walks", "slope_walk/hybrid", "stick_real.png", "slope_walk_stick.png"),
    ("slopes", "", "robust_slopes_survival.png", "robust_slopes_survival.png"),
    ("learn", "", "learning_curve.png", "learning_curve.png"),
    ("curves", "", "residual_learning_curve.png", "learning_curves_ppo_garic.png"),
)
TABLE_BEGIN, TABLE_END = "<!-- paper:table -->", "<!-- /paper:table -->"


class PaperError(RuntimeError):
    pass


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                              cwd=Path(__file__).resolve().parent).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return ""


def commit_stamp() -> str:
    """The checkout's commit (short hash), ``+dirty`` when tracked files differ from it."""
    head = _git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return head + ("+dirty" if dirty else "")


def run_part(part: Part, runs: Path) -> Path:
    """``bipedrl run`` of ``part`` into ``runs/<name>`` (replacing an earlier one)."""
    out = runs / part.name
    key = "hydra.sweep.dir" if part.sweep else "hydra.run.dir"
    cmd = [sys.executable, "-m", "bipedrl.cli", part.command, *(["-m"] if part.sweep else []),
           *part.overrides, f"{key}={out}", "--overwrite"]
    print(f"bipedrl paper: {shlex.join(cmd[3:])}", flush=True)
    stamp = commit_stamp()  # the checkout the runs start from (a commit during them is not)
    code = subprocess.run(cmd).returncode
    if code != 0:
        raise PaperError(f"{part.name}: `{shlex.join(cmd[3:])}` ended with exit status {code}")
    (out / STAMP_FILE).write_text(stamp + "\n")
    return out


STAMP_FILE = "paper_commit.txt"
"""In each part's folder: the commit its runs were made at (what ``--keep`` says it reused)."""


def part_commit(out: Path) -> str:
    """The commit a part's folder was made at (:data:`STAMP_FILE`), or "an unrecorded commit"
    for a folder made before the stamp was written."""
    f = out / STAMP_FILE
    return f.read_text().strip() if f.is_file() else "an unrecorded commit"


def finished(part: Part, runs: Path) -> bool:
    """Whether ``runs/<part>`` holds a finished run of the part (every job a summary.csv whose
    status is not ``running``; a sweep with as many jobs as its launch recorded)."""
    out = runs / part.name
    if not out.is_dir():
        return False
    if not part.sweep:
        jobs = [out] if (out / "summary.csv").is_file() else []
    else:
        jobs = _jobs(out)
        launched = [p for p in out.iterdir() if p.is_dir() and (p / ".hydra").is_dir()]
        if len(jobs) != len(launched):
            return False
    # a train folder's summary.csv is written at its end: it has no status column
    return bool(jobs) and all(_summary(j).get("status", "completed") != "running" for j in jobs)


def _jobs(sweep: Path) -> list[Path]:
    return sorted(p for p in sweep.iterdir() if (p / "summary.csv").is_file())


def _summary(job: Path) -> pd.Series:
    return pd.read_csv(job / "summary.csv").iloc[0]


def find_job(sweep: Path, experiment: str, controller: str) -> Path:
    for job in _jobs(sweep):
        s = _summary(job)
        if s["experiment"] == experiment and s["controller"] == controller:
            return job
    raise PaperError(f"{sweep}: no job of {experiment} under {controller}")


def _mm(x: float) -> str:
    return "" if not math.isfinite(x) else f"{1e3 * x:.1f}"


def _status(s: pd.Series) -> str:
    if s["status"] == "fell":
        return f"fell at {float(s['fall_time_s']):.2f} s"
    return str(s["status"])


def _touchdowns(job: Path) -> str:
    """Measured minus nominal touch-down, ms (min … max over the nominal touch-downs, each with
    the measured one of ``steps.csv`` nearest to it: a foot that lands again later, or a hop,
    is not a step of the plan)."""
    path = job / "steps.csv"
    if not path.is_file():
        return ""
    st = pd.read_csv(path).dropna(subset=["t_touchdown_nominal_s"])
    if st.empty:
        return ""
    st = st.assign(d=1e3 * (st["t_touchdown_s"] - st["t_touchdown_nominal_s"]))
    d = st.loc[st["d"].abs().groupby(st["t_touchdown_nominal_s"]).idxmin(), "d"]
    lo, hi = float(d.min()), float(d.max())
    return f"{lo:+.0f} ms" if round(lo) == round(hi) else f"{lo:+.0f} … {hi:+.0f} ms"


def run_row(job: Path, name: str) -> str:
    s = _summary(job)
    peak = float(s["impact_peak_fz"]) if pd.notna(s["impact_peak_fz"]) else math.nan
    return (f"| {name} | {_status(s)} | {_mm(float(s['zmp_err_rms_x']))} / "
            f"{_mm(float(s['zmp_err_rms_y']))} | {100 * float(s['safety_zone_fraction']):.1f} % | "
            f"{_touchdowns(job)} | {'' if not math.isfinite(peak) else f'{peak:.0f} N'} |")


RUN_HEADER = ("| run | result | ZMP error RMS x / y [mm] | ZMP in Z1 | touch-down − nominal | "
              "landing peak (30 ms) |\n| --- | --- | --- | --- | --- | --- |")


def headline_table(sweep: Path) -> str:
    rows = [run_row(find_job(sweep, "slope_3deg", c), f"`slope_3deg`, `{c}`")
            for c in ("tracking", "hybrid")]
    return "\n".join([RUN_HEADER, *rows])


def walks_table(sweep: Path) -> str:
    rows = []
    for e in ("flat_walk", "slope_walk"):
        for c in ("tracking", "tracking_pi", "hybrid"):
            rows.append(run_row(find_job(sweep, e, c), f"`{e}`, `{c}`"))
    return "\n".join([RUN_HEADER, *rows])


def learning_table(run: Path) -> str:
    L = pd.read_csv(run / "learning.csv")
    e = 1e3 * L["zmp_err_rms"].to_numpy()
    last = e[-10:].mean()
    falls = int((L["status"] == "fell").sum())
    return "\n".join([
        "| episodes | falls | ZMP error RMS, first episode | mean of the last 10 | ratio | "
        "σ, first → last episode [N·m] |", "| --- | --- | --- | --- | --- | --- |",
        f"| {len(L)} | {falls} | {e[0]:.1f} mm | {last:.2f} mm | {last / e[0]:.3f} | "
        f"{float(L['sigma_mean'].iloc[0]):.3f} → {float(L['sigma_mean'].iloc[-1]):.3f} |"])


def curves_table(sweep: Path) -> str:
    """Per algorithm, mean ± std over its seeds of the evaluation's return, ZMP error RMS and
    fallen fraction: at the start (0 env steps), best over the curve (ZMP error), at the end."""
    by: dict[str, list[pd.DataFrame]] = {}
    for job in _jobs(sweep):
        by.setdefault(str(_summary(job)["algo"]), []).append(pd.read_csv(job / "learning.csv"))

    def ms(x: list[float], k: float = 1e3, fmt: str = ".1f") -> str:
        m, sd = k * float(pd.Series(x).mean()), k * float(pd.Series(x).std(ddof=0))
        return f"{m:{fmt}} ± {sd:{fmt}}"

    rows = ["| algorithm | seeds | env steps | return at 0 → at the end | ZMP error RMS at 0 [mm] "
            "| best [mm] | at the end [mm] | fell at 0 → at the end |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for algo, curves in sorted(by.items()):
        first = [float(c["zmp_err_rms"].iloc[0]) for c in curves]
        best = [float(c["zmp_err_rms"].min()) for c in curves]
        last = [float(c["zmp_err_rms"].iloc[-1]) for c in curves]
        f0 = [float(c["fell_fraction"].iloc[0]) for c in curves]
        f1 = [float(c["fell_fraction"].iloc[-1]) for c in curves]
        r0 = [float(c["return_mean"].iloc[0]) for c in curves]
        r1 = [float(c["return_mean"].iloc[-1]) for c in curves]
        steps = int(min(int(c["env_steps"].iloc[-1]) for c in curves))
        rows.append(f"| `{algo}` | {len(curves)} | ≥ {steps:,} | {ms(r0, 1.0, '.0f')} → "
                    f"{ms(r1, 1.0, '.0f')} | {ms(first)} | {ms(best)} | "
                    f"{ms(last)} | {ms(f0, 100, '.0f')} % → {ms(f1, 100, '.0f')} % |")
    return "\n".join(rows)


def _cell(job: Path, summary: pd.Series) -> tuple[str, str]:
    """(the cell, the mix) of a job of the ``model`` / ``payloads`` / ``pushes`` parts, read
    from its overrides: a link group's model error, a payload or a push; the mix is the
    controller (of its ``summary``) with the observer and the legs' yield named when an override
    turns them on."""
    from bipedrl.report import saved

    cell, mix = "", str(summary["controller"])
    for o in (str(x) for x in saved.overrides(job)):
        key, _, val = o.partition("=")
        if key == "robot.model_error":
            m = re.fullmatch(r"\{(\w+):\{mass:([\d.]+)\}\}", val)
            cell = f"{m.group(1)} model ×{m.group(2)}" if m else val
        elif key == "disturbance.payload_kg":
            cell = f"payload {float(val):g} kg"
        elif key == "disturbance.impulses":
            ph = re.search(r"phase:([\d.]+)", val)
            imp = re.search(r"impulse:\[([-\d.]+),([-\d.]+),", val)
            if ph and imp:
                ix, iy = float(imp.group(1)), float(imp.group(2))
                axis, v = ("x", ix) if ix else ("y", iy)
                cell = f"{'+' if v > 0 else '−'}{axis} {abs(v):g} N·s at {float(ph.group(1)):g}"
        elif key == "controller.observer_tau" and float(val) > 0:
            mix += f" + observer ({float(val):g} s)"
        elif key == "controller.stabilizer.leg_damper" and float(val) > 0:
            mix += " + legs' yield"
    return cell, mix


def _forces(job: Path, weight: float) -> tuple[float, float]:
    """The largest summed sole force over the walk and the largest landing strike, in body
    weights (m·g): metrics.csv's fz_left + fz_right, steps.csv's peak_fz."""
    m = pd.read_csv(job / "metrics.csv", usecols=["fz_left", "fz_right"])
    total = float((m["fz_left"] + m["fz_right"]).max())
    st = job / "steps.csv"
    strike = float(pd.read_csv(st)["peak_fz"].max()) if st.is_file() else math.nan
    return total / weight, strike / weight


def cells_table(sweep: Path) -> str:
    """Per cell (rows) and mix (columns): walks standing of those run, the fall times, and for
    the walks that stand the largest summed sole force and landing strike in m·g (each the
    largest over the seeds)."""
    by: dict[tuple[str, str], list[tuple[str, float, float, float]]] = {}
    for job in _jobs(sweep):
        s = _summary(job)
        f, strike = _forces(job, float(s["robot_mass_kg"]) * 9.81)
        fall = float(s["fall_time_s"]) if s["status"] == "fell" else math.nan
        by.setdefault(_cell(job, s), []).append((str(s["status"]), fall, f, strike))
    cells = sorted({c for c, _ in by})
    mixes = sorted({m for _, m in by})
    rows = ["| cell | " + " | ".join(f"`{m}`" for m in mixes) + " |",
            "| --- |" + " --- |" * len(mixes)]
    totals = dict.fromkeys(mixes, 0)
    runs = dict.fromkeys(mixes, 0)
    for c in cells:
        out = []
        for m in mixes:
            jobs = by.get((c, m), [])
            ok = [j for j in jobs if j[0] == "completed"]
            falls = [f"{j[1]:.2f}" for j in jobs if j[0] == "fell"]
            totals[m] += len(ok)
            runs[m] += len(jobs)
            txt = f"{len(ok)}/{len(jobs)}"
            if falls:
                txt += f" (fell {', '.join(falls)} s)"
            if ok:
                txt += (f"; ΣF {max(j[2] for j in ok):.2f}, strike "
                        f"{max(j[3] for j in ok):.2f} m·g")
            out.append(txt)
        rows.append(f"| {c} | " + " | ".join(out) + " |")
    rows.append("| **stand** | " + " | ".join(f"**{totals[m]}/{runs[m]}**" for m in mixes) + " |")
    return "\n".join(rows)


def slopes_table(sweep: Path) -> str:
    from bipedrl.report import robustness

    return robustness.markdown(robustness.slope_table(_jobs(sweep)))


def copy_figures(runs: dict[str, Path], figures: Path) -> list[Path]:
    figures.mkdir(parents=True, exist_ok=True)
    out = []
    for part, job, name, dest in FIGURES:
        if part not in runs:
            continue
        folder = runs[part]
        if job:
            folder = find_job(folder, *job.split("/"))
        src = folder / "figures" / name
        if not src.is_file():
            raise PaperError(f"{src}: not drawn by the report")
        shutil.copyfile(src, figures / dest)
        out.append(figures / dest)
    return out


def engines_section(runs: dict[str, Path]) -> list[str]:
    from bipedrl.report.engines import runs_markdown, sweeps_markdown

    lines = ["## A second engine: MuJoCo", "",
             "The same runs with `sim=mujoco`: the same generated robot, the same footpad law "
             "(our code, applied to the bodies as external forces on either engine) and the same "
             "controller, integrated by MuJoCo instead of PyBullet (both at the 1 ms control "
             "step). Differences are MuJoCo − PyBullet; the largest differences over time are "
             "taken over every row of metrics.csv.", ""]
    pairs = []
    for part, e, c in ENGINE_RUNS:
        if part in runs:
            pairs.append((f"`{e}`, `{c}`", find_job(runs[part], e, c),
                          find_job(runs["engines"], e, c)))
    if pairs:
        lines += [runs_markdown(pairs), ""]
    if "slopes_mujoco" in runs and "slopes" in runs:
        lines += ["`robust_slopes` under `hybrid` on both engines: "
                  + sweeps_markdown(runs["slopes"], runs["slopes_mujoco"]), ""]
    return lines


def results_markdown(runs: dict[str, Path], stamp: str, command: str, removed: str,
                     wall_s: float, reused: Path | None = None,
                     kept: tuple[tuple[str, str], ...] = ()) -> str:
    lines = ["# Results", "",
             f"Written by `{command}` at commit `{stamp}` on "
             f"{time.strftime('%Y-%m-%d %H:%M %Z')} ({wall_s / 60:.1f} min); every number and "
             "figure below comes from the run folders that command made (seed 0 unless said; "
             "units SI, lengths in mm where said)"
             + (f"; reused (`--keep`) from an earlier run of it on the same runs folder: "
                f"{', '.join(f'`{k}` (made at `{c}`)' for k, c in kept)}" if kept else "")
             + ". Do not edit by hand: run it again.", ""]
    if "headline" in runs:
        lines += ["## The slope half-step (Fig. 8, 9)", "",
                  "`slope_3deg`: one half-step of 0.40 m in 0.75 s on ground inclined γ1 = 3°, "
                  "γ2 = 2° (unknown to the nominal gait), from the paper's initial deviation Δq. "
                  "`tracking` is P1 alone (eq. 3); `hybrid` is the controller of Fig. 4 "
                  "(P1 on q_ref + GARIC P2 + impact P3).", "",
                  headline_table(runs["headline"]), "",
                  "![Fig. 8](figures/fig08_slope_3deg.png)", "",
                  "![Fig. 9](figures/fig09_slope_3deg.png)", ""]
    if "walks" in runs:
        lines += ["## Walks: the controllers compared", "",
                  "10-step walks (`gait=walk`: 0.40 m steps of 0.75 s) on flat ground and on "
                  "the 3° / 2° slope, where the robot stands upright at t = 0 with its soles "
                  "on the slope (`terrain.start=upright`; the half-step above starts "
                  "perpendicular to it, as the paper's). The touch-downs are those of "
                  "`steps.csv` (a sole's force "
                  "above 10 N after ≥ 5 ms below it), the landing peak the largest strike of "
                  "the walk.", "", walks_table(runs["walks"]), "",
                  "![slope walk](figures/slope_walk_stick.png)", ""]
    if "slopes" in runs:
        n = len(_jobs(runs["slopes"]))
        lines += ["## Robustness over slopes", "",
                  f"`robust_slopes` under `hybrid`: the 10-step walk on γ1 ∈ {{−5, −3, −1, 0, 1, "
                  f"3, 5}}° × γ2 ∈ {{−3, −2, 0, 2, 3}}° × seeds 0–2 ({n} walks), each "
                  "starting upright on its slope"
                  + (f"; this sweep was reused from `{reused}` (`--sweep`), not run by the "
                     "command above" if reused is not None else "") + ".", "",
                  slopes_table(runs["slopes"]), "",
                  "![survival map](figures/robust_slopes_survival.png)", ""]
    if "learn" in runs:
        lines += ["## Learning (GARIC, Sect. 4.2)", "",
                  "`slope_ssp_learn`: the single support of the slope half-step (0.55 s) "
                  "repeated as episodes, GARIC (eq. 4–10) learning from an all-zero rule base "
                  "(graded reinforcement, learner ticks of 1 ms).", "",
                  learning_table(runs["learn"]), "",
                  "![learning curve](figures/learning_curve.png)", ""]
    if "residual" in runs:
        rows = [RUN_HEADER]
        if "walks" in runs:
            rows.append(run_row(find_job(runs["walks"], "slope_walk", "hybrid"),
                                "`slope_walk`, `hybrid`"))
        rows.append(run_row(runs["residual"], "`slope_walk`, `hybrid_residual`"))
        lines += ["## A learned residual (Gymnasium, stable-baselines3)", "",
                  "`hybrid_residual`: `hybrid` with a policy trained by `bipedrl train` "
                  "(`experiment=train_residual`, PPO, 60,416 env steps; the shipped "
                  "`bipedrl/policies/residual_ppo.zip`, its command in "
                  "`bipedrl/policies/README.md`) adding bounded offsets to q_ref's desired ZMP "
                  "and ankle references at 50 Hz; `bipedrl/BipedWalk-v0` is the environment it "
                  "was trained in.", "", "\n".join(rows), ""]
    robust = [(k, t) for k, t in (
        ("model", "each link group's mass in the controller's model 20 % light (×0.8) or heavy "
                  "(×1.2), the plant as Table 1, 5 N of noise on every sole sensor, seeds 0–2 "
                  "(`robust_model`)"),
        ("payloads", "10 or 15 kg on the plant's upper trunk, unknown to the model, 5 N of "
                     "sensor noise, seeds 0–2 (`robust_payload`)"),
        ("pushes", "an impulse on the trunk (0.3 m above its frame, over 50 ms) at phase 0, "
                   "0.25, 0.5, 0.75 of the 4th single support, 20 N·s sagittal and 10 N·s "
                   "lateral, each sign, seed 0 (`robust_push_signs`)")) if k in runs]
    if robust:
        lines += ["## Model error, payloads and pushes", "",
                  "The 10-step flat walk under `hybrid` with its two newest pieces each switched "
                  "off and on: P1's model-error observer (`controller.observer_tau` 0 / 0.05 s) "
                  "and the legs' yield (`controller.stabilizer.leg_damper` 0 / 2500 N·s/m, "
                  "`bipedrl/control/qref/compliance.py`). `hybrid + observer (0.05 s) + legs' "
                  "yield` is `hybrid` as shipped; plain `hybrid` here has both off (the capture "
                  "step, `controller.stabilizer.capture`, on in every column). Each cell: walks "
                  "standing of those run, the fall times, "
                  "and for the walks that stand the largest summed sole force (ΣF) and landing "
                  "strike over the walk in body weights.", ""]
        for k, text in robust:
            lines += [f"{text[0].upper()}{text[1:]}:", "", cells_table(runs[k]), ""]
    if "curves" in runs:
        lines += ["## Learning curves: a PPO residual and GARIC on the same episodes", "",
                  "`bipedrl train experiment=train_residual`, seeds 0–2, "
                  f"{CURVE_STEPS:,} env steps (50 Hz) each: every episode the 10-step slope walk "
                  "under `hybrid` on ground, model mass and sensor noise drawn from the ranges "
                  "of `conf/experiment/train_residual.yaml` (γ1 ∈ [−3, 3]°, γ2 ∈ [−2, 2]°, one "
                  "sagittal push of 10–14 N·s, either sign, in one of steps 1–8: the band where "
                  "`hybrid` falls and a residual on its inputs can stand, "
                  "`scripts/residual_probe.py --pushes`), the same sequence for both learners. "
                  "`ppo`: a residual policy (stable-baselines3) on q_ref's desired ZMP and "
                  "ankle references; `garic`: the residual held at zero and the controller's "
                  "own GARIC learner (P2) kept from episode to episode. Each evaluation runs "
                  f"{CURVE_EVAL[1]} fixed draws of the conditions every {CURVE_EVAL[0]:,} env "
                  "steps, the policy deterministic, GARIC frozen; the return is "
                  "`env.reward`'s (1 per env step standing, less the squared ZMP error, a fall "
                  "ends it).", "",
                  curves_table(runs["curves"]), "",
                  "![learning curves](figures/learning_curves_ppo_garic.png)", ""]
    if "engines" in runs:
        lines += engines_section(runs)
    if removed.strip():
        lines += ["## Tried and removed", "",
                  "Alternatives measured worse and removed from the code (from "
                  "`docs/removed.md`: what it was, what was measured, the commit where the code "
                  "lived).", "", removed.strip(), ""]
    return "\n".join(lines)


def readme_table(runs: dict[str, Path], stamp: str) -> str:
    """The README's one results table (the walks), with where it came from."""
    return "\n".join([
        TABLE_BEGIN,
        f"(Written by `nox -s paper` at commit `{stamp}`; more in "
        "[docs/results.md](docs/results.md).)", "", walks_table(runs["walks"]), TABLE_END])


def splice_readme(readme: Path, table: str) -> None:
    text = readme.read_text()
    a, b = text.find(TABLE_BEGIN), text.find(TABLE_END)
    if a < 0 or b < a:
        raise PaperError(f"{readme}: no {TABLE_BEGIN} … {TABLE_END} block to write the table into")
    readme.write_text(text[:a] + table + text[b + len(TABLE_END):])


def paper(runs: Path, docs: Path, readme: Path | None, only: list[str], sweep: Path | None,
          command: str, keep: bool = False) -> Path:
    """Run, report and write; returns the path of results.md."""
    from bipedrl.report import make_report

    t0 = time.perf_counter()
    stamp = commit_stamp()
    made: dict[str, Path] = {}
    kept: list[tuple[str, str]] = []  # (part, the commit its folder was made at)
    for part in PARTS:
        if only and part.name not in only:
            continue
        if part.name == "slopes" and sweep is not None:
            made[part.name] = sweep
        elif keep and finished(part, runs):
            print(f"bipedrl paper: {part.name}: reusing {runs / part.name} (--keep)", flush=True)
            made[part.name] = runs / part.name
            kept.append((part.name, part_commit(runs / part.name)))
        else:
            made[part.name] = run_part(part, runs)
        print(f"bipedrl paper: report {made[part.name]}", flush=True)
        if part.sweep:
            make_report(made[part.name])
        else:  # only its learning figures: a 40-episode run's full report (the animation of
            from bipedrl.report.learning import learning_figures  # every episode) takes minutes

            learning_figures(made[part.name])
    if "walks" in made:  # the stick figure of one walk (its full report animates 12 s)
        from bipedrl.report.figures import real_stick_figure

        job = find_job(made["walks"], "slope_walk", "hybrid")
        real_stick_figure(job, "slope_walk, hybrid (seed 0)")
    copy_figures(made, docs / "figures")
    removed = docs / "removed.md"
    text = removed.read_text() if removed.is_file() else ""
    results = docs / "results.md"
    results.write_text(results_markdown(made, stamp, command, text, time.perf_counter() - t0,
                                        sweep if "slopes" in made else None, tuple(kept)))
    if readme is not None and "walks" in made:
        # the table's runs, stamped with the commit they were made at (reused: their own)
        splice_readme(readme, readme_table(made, dict(kept).get("walks", stamp)))
    return results


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(
        prog="bipedrl paper",
        description="Run the experiments behind docs/results.md, report them, copy the README's "
                    "figures to docs/figures/ and write docs/results.md.")
    p.add_argument("--runs", type=Path, default=Path("runs/paper"),
                   help="folder for the run folders (each part replaces its own)")
    p.add_argument("--docs", type=Path, default=Path("docs"), help="where results.md goes")
    p.add_argument("--readme", type=Path, default=Path("README.md"),
                   help="README whose results table is rewritten ('' for none)")
    p.add_argument("--only", nargs="*", default=[], choices=[q.name for q in PARTS],
                   help="only these parts (results.md then has only their sections)")
    p.add_argument("--sweep", type=Path, default=None,
                   help="a finished robust_slopes sweep under hybrid to reuse instead of running")
    p.add_argument("--keep", action="store_true",
                   help="reuse the parts already finished in --runs instead of running them")
    a = p.parse_args(argv)
    command = shlex.join(["bipedrl", "paper", *argv])
    try:
        path = paper(a.runs, a.docs, a.readme if str(a.readme) else None, a.only, a.sweep,
                     command, a.keep)
    except PaperError as e:
        print(f"bipedrl paper: error: {e}", file=sys.stderr)
        return 1
    print(path)
    return 0
