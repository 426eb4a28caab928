"""``bipedrl report``: figures and ``report.md`` from run folders.

A report reads only the run folder — its ``.hydra/config.yaml``, ``metrics.csv``,
``summary.csv`` (and ``learning.csv`` where a learner ran) — so any run can be
redrawn later on any machine. A folder without ``summary.csv`` whose subfolders
have one is a sweep: its report overlays the runs and tabulates their summaries.
"""

from __future__ import annotations

from pathlib import Path

from bipedrl.report.figures import run_figures, sweep_figures
from bipedrl.report.tables import markdown_summary

__all__ = ["make_report"]


def make_report(folder: str | Path) -> list[Path]:
    """Write ``figures/*.png`` and ``report.md`` in ``folder``; return the written paths."""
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
    lines = [f"# bipedrl report: {folder.name}", "", markdown_summary(runs), ""]
    for f in figs:
        lines += [f"![{f.stem}](figures/{f.name})", ""]
    md.write_text("\n".join(lines))
    return [*figs, md]
