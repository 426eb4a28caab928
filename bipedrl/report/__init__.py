"""``bipedrl report``: figures and ``report.md`` from run folders.

A report reads only the run folder — its ``.hydra/config.yaml``, ``metrics.csv``,
``summary.csv``, ``log.mcap`` (``/tf`` for the stick figure), ``nominal.npz`` (nominal runs) and
``learning.csv`` where a learner ran — so any run can be redrawn later on any machine.

Figures per kind of folder (in ``<folder>/figures/``):

* every run: ``joints.png``, ``sole_forces.png``, ``zmp.png`` (ZMP, COM, error and margin),
  titled with the run;
* nominal gait (``experiment=nominal``, has ``nominal.npz``): ``fig06_stick.png`` + ``.gif``
  (Fig. 6), ``fig07_nominal.png`` (Fig. 7, paper numbering with the support leg of the first
  single support), ``zmp_topview.png`` (model vs planned ZMP over the footprints);
* physics run with a gait (phase ≠ stand): ``fig08_zmp_err_x.png``, ``fig09_zmp_err_y.png``
  (with the Z1 bounds, the measured support shaded, measured and nominal touch-downs marked),
  ``fig10_dq.png``, ``fig11_dqd.png`` (support leg 1–6, swing 7–12, trunk 13–14),
  ``fig13_impact_force.png`` (F_x, F_y, F_z of the landing and the supporting foot) and
  ``fig14_impact_zmp.png`` (ZMP error and driving torques) around the measured touch-down of
  :mod:`bipedrl.recording.steps` (:mod:`bipedrl.report.impact`), ``zmp_topview.png`` and
  ``stick_real.png`` (the simulated motion from ``/tf``);
* every run with ``/tf``: ``animation.gif`` and ``anim_touchdown_<k>.png``
  (:mod:`bipedrl.report.animation`);
* learning runs: the figures of :mod:`bipedrl.report.learning`, or Fig. 12 from R̂ where a
  learner ran (R̂ is empty without one);
* a sweep folder (no ``summary.csv``, subfolders with one) of up to
  :data:`~bipedrl.report.aggregate.AGGREGATE_OVER` runs: Fig. 8 / 9 / 13 / 14 overlays,
  one colour per controller (:mod:`bipedrl.report.style`, the same in every report), labelled
  by controller and what else varies; ``report.md`` adds mean ± std over seeds, and the
  robustness tables of :mod:`bipedrl.report.robustness` where the sweep varies slopes, pushes
  or model error and sensor noise; a larger sweep: ``sweep_aggregate.png`` (mean ± 95 %
  interval per group, the outliers named; :mod:`bipedrl.report.aggregate`), its outliers
  listed in report.md, the same tables.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from bipedrl.interrupts import check as check_interrupt
from bipedrl.interrupts import interrupt_inside
from bipedrl.report import aggregate, robustness
from bipedrl.report.figures import run_figures, sweep_figures
from bipedrl.report.load import (
    FINISHED,
    STAGING_PREFIX,
    ReportError,
    RunInput,
    inspect_run,
    publish,
    remove_stale_staging,
    stage,
    unfinished_run,
)
from bipedrl.report.tables import comparison_table, markdown_summary

__all__ = ["ReportError", "make_report"]


def _jobs(folder: Path) -> list[Path]:
    """The job folders of a sweep: every subfolder Hydra made (``.hydra/``) or that holds a
    summary.csv, whether or not the job finished."""
    return sorted(p for p in folder.iterdir() if p.is_dir() and not p.name.startswith(".")
                  and ((p / ".hydra").is_dir() or (p / "summary.csv").exists()))


def _train_runs(folder: Path) -> list[str | Path]:
    """``folder`` itself when it is a ``bipedrl train`` run, else its subfolders that are
    (the seeds of one training, side by side); [] for anything else."""
    from bipedrl.report.residual_curves import is_train_run

    if is_train_run(folder):
        return [folder]
    if (folder / "summary.csv").exists():
        return []
    return [p for p in sorted(folder.iterdir()) if p.is_dir() and is_train_run(p)]


def make_report(folder: str | Path) -> list[Path]:
    """Write ``figures/*.png`` and ``report.md`` in ``folder``; return the written paths.
    Raises FileNotFoundError for a folder that is neither a run nor a sweep, and
    :class:`ReportError` (one line) for one that cannot be reported; then figures/ and
    report.md are as they were (see :mod:`bipedrl.report.load`)."""
    folder = Path(folder)
    trained = _train_runs(folder)
    if trained:  # ``bipedrl train`` folders: their learning curve (issue 28)
        from bipedrl.report.residual_curves import residual_learning_figure

        return [residual_learning_figure(trained, folder / "figures" /
                                         "residual_learning_curve.png")]
    remove_stale_staging(folder)
    sweep = not (folder / "summary.csv").exists()
    if sweep:
        jobs = _jobs(folder)
        if not jobs:
            why = unfinished_run(folder)
            if why is not None:
                raise ReportError(why)
            raise FileNotFoundError(f"{folder}: neither a run folder (summary.csv) nor a sweep")
        large = len(jobs) > aggregate.AGGREGATE_OVER  # aggregates: summaries only
        runs = [inspect_run(j, require_summary=False, quick=large) for j in jobs]
    else:
        runs = [inspect_run(folder, require_summary=True)]
    staging = folder / f"{STAGING_PREFIX}{os.getpid()}"
    shutil.rmtree(staging, ignore_errors=True)
    try:
        figs = _draw(runs, staging, sweep)
        (staging / "report.md").write_text(_markdown(folder, runs, figs))
        check_interrupt()  # a Ctrl-C that Python dropped (in a callback) still stops it here
        publish(staging, folder)
    except ReportError:
        raise
    except Exception as e:
        if interrupt_inside(e):  # Ctrl-C inside matplotlib's writer, which then failed itself
            raise KeyboardInterrupt from e
        text = str(e).strip().splitlines()
        cause = f"{type(e).__name__}: {text[0]}" if text else type(e).__name__
        raise ReportError(f"{folder}: the report could not be drawn ({cause}); figures/ and "
                          "report.md are as they were") from e
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return [*(folder / "figures" / f.name for f in figs), folder / "report.md"]


def _draw(runs: list[RunInput], staging: Path, sweep: bool) -> list[Path]:
    """Figures into ``staging/figures`` from staging views of the runs."""
    if not sweep:
        view = stage(runs[0], staging)
        return run_figures(view) if runs[0].metrics_ok else []
    staging.mkdir(parents=True)
    drawn = [r for r in runs if r.summary is not None and r.metrics_ok]
    if len(runs) > aggregate.AGGREGATE_OVER:  # aggregates, not an overlay of every run
        figs = [aggregate.figure([r.folder for r in drawn], staging / "figures")] if drawn else []
    else:
        views = [stage(r, staging / r.folder.name) for r in drawn]
        figs = sweep_figures(staging, views) if views else []
    slopes = robustness.slope_table([r.folder for r in runs])
    if robustness.is_slope_sweep(slopes):  # issue 13: survival and ZMP error over γ1 × γ2
        (staging / "figures").mkdir(exist_ok=True)
        figs += robustness.maps(slopes, staging / "figures")
    return figs


def _markdown(folder: Path, runs: list[RunInput], figs: list[Path]) -> str:
    tabled = [r.folder for r in runs if r.summary is not None]
    lines = [f"# bipedrl report: {folder.name}", ""]
    warnings = [(r, w) for r in runs for w in r.warnings]
    if warnings:
        lines += ["## Warnings", ""]
        lines += [f"- `{r.folder.name}`: {w}" for r, w in warnings]
        lines += [""]
    lines += ["## Summary", "",
              "Units: lengths m, angles rad (slopes deg), times s; columns: docs/outputs.md.",
              ""]
    lines += [markdown_summary(tabled) if tabled else "(no run has a summary.csv)", ""]
    left_out = [r for r in runs if r.status not in FINISHED]
    if len(runs) > 1 and left_out:
        lines += ["## Not averaged", "",
                  f"Only runs with status {', '.join(FINISHED)} are averaged below; these are "
                  "not:", ""]
        lines += [f"- `{r.folder.name}`: {r.problem or 'status ' + r.status}"
                  for r in left_out]
        lines += [""]
    slopes = robustness.slope_table([r.folder for r in runs]) if len(runs) > 1 else None
    if slopes is not None and robustness.is_slope_sweep(slopes):
        lines += ["## Robustness over slopes", "",
                  "Falls are outcomes here: every completed or fallen job counts.", "",
                  robustness.markdown(slopes), ""]
    pushes = robustness.push_table([r.folder for r in runs]) if len(runs) > 1 else None
    if pushes is not None and robustness.is_push_sweep(pushes):
        lines += ["## Pushes: the largest impulse survived", "",
                  "Per phase of the step and direction; falls are outcomes here.", "",
                  robustness.push_markdown(pushes), ""]
    models = robustness.model_table([r.folder for r in runs]) if len(runs) > 1 else None
    if models is not None and robustness.is_model_sweep(models):
        lines += ["## Model error and sensor noise", "",
                  "Per cell: the controller's model error (factors on its link masses and "
                  "inertias; the plant keeps Table 1) and the σ of the noise on each sole "
                  "sensor. Falls are outcomes here; the ZMP error RMS of a run that fell is "
                  "over the time until its fall. Mean ± 95 % CI (Student t) over seeds where "
                  "a cell has several.", "", robustness.model_markdown(models), ""]
    if len(runs) > aggregate.AGGREGATE_OVER:
        counted = [r.folder for r in runs if r.summary is not None and r.metrics_ok]
        lines += ["## Outliers", "", f"More than {aggregate.AGGREGATE_OVER} runs: the figure "
                  "draws aggregates per group (`sweep_aggregate.png`); the runs that stand out, "
                  "by name:", "", aggregate.outliers_markdown(counted) if counted else "(none)",
                  ""]
    finished = [r.folder for r in runs if r.status in FINISHED]
    compare = comparison_table(finished) if len(finished) > 1 else ""
    if compare:
        lines += ["## Comparison over seeds", "", compare, ""]
    lines += ["## Figures", ""]
    for f in figs:
        lines += [f"- `figures/{f.name}`", "", f"![{f.stem}](figures/{f.name})", ""]
    if any(f.name == "fig06_stick.png" for f in figs):
        lines += ["- `figures/fig06_stick.gif` (animation of Fig. 6)", ""]
    return "\n".join(lines)
