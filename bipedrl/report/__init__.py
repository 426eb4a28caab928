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
* a sweep folder (no ``summary.csv``, subfolders with one): Fig. 8 / 9 / 13 / 14 overlays,
  one colour per controller (:mod:`bipedrl.report.style`, the same in every report), labelled
  by controller and what else varies; ``report.md`` adds mean ± std over seeds.
"""

from __future__ import annotations

from pathlib import Path

from bipedrl.report.figures import run_figures, sweep_figures
from bipedrl.report.tables import comparison_table, markdown_summary

__all__ = ["make_report"]


def make_report(folder: str | Path) -> list[Path]:
    """Write ``figures/*.png`` and ``report.md`` in ``folder``; return the written paths.
    Raises FileNotFoundError for a folder that is neither a run nor a sweep."""
    folder = Path(folder)
    if (folder / "summary.csv").is_file():
        runs = [folder]
        figs = run_figures(folder)
    else:
        runs = sorted(p.parent for p in folder.glob("*/summary.csv"))
        if not runs:
            raise FileNotFoundError(f"{folder}: neither a run folder (summary.csv) nor a sweep")
        figs = sweep_figures(folder, runs)
    md = folder / "report.md"
    lines = [f"# bipedrl report: {folder.name}", "", "## Summary", "",
             "Units: lengths m, angles rad (slopes deg), times s; see the README column table.",
             "", markdown_summary(runs), ""]
    compare = comparison_table(runs) if len(runs) > 1 else ""
    if compare:
        lines += ["## Comparison over seeds", "", compare, ""]
    lines += ["## Figures", ""]
    for f in figs:
        lines += [f"- `figures/{f.name}`", "", f"![{f.stem}](figures/{f.name})", ""]
    gif = folder / "figures" / "fig06_stick.gif"
    if gif.is_file():
        lines += ["- `figures/fig06_stick.gif` (animation of Fig. 6)", ""]
    md.write_text("\n".join(lines))
    return [*figs, md]
