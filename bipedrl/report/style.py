"""What every figure of the report shares: the Agg backend, how a figure is written, one colour
per controller (the same in every figure of a report) and legends placed outside the data."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 120

CONTROLLER_COLOURS = {
    "tracking": "tab:blue", "tracking_pi": "tab:orange", "tracking_rl": "tab:green",
    "hybrid": "tab:red", "tracking_impact": "tab:purple", "stand_pd": "tab:brown",
    "hybrid_weight": "tab:cyan", "none": "black",
    "hybrid_residual": "tab:olive",
}
"""Colour of each controller mix (conf/controller), fixed so that a controller has one colour
in every figure of every report."""
_SPARE = ["tab:olive", "tab:gray", "gold", "navy"]
JOINT_STYLES = ("-", "--", ":")
"""Line styles of the joints of one panel when colour means the controller."""


def controller_colour(name: str) -> str:
    """The colour of controller ``name`` (:data:`CONTROLLER_COLOURS`; an unknown name gets a
    spare colour fixed by its spelling)."""
    if name in CONTROLLER_COLOURS:
        return CONTROLLER_COLOURS[name]
    return _SPARE[sum(map(ord, str(name))) % len(_SPARE)]


def nested_width(i: int, n: int) -> float:
    """Line width of curve ``i`` of ``n`` overlaid: the first drawn widest, so that runs whose
    curves coincide show as nested colours instead of the last one hiding the others."""
    return 1.3 + 1.1 * (n - 1 - i)


def legend_outside(ax, **kw):
    """A legend to the right of ``ax``, outside the data (the figure is saved tight)."""
    kw.setdefault("fontsize", 8)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def save_figure(fig: plt.Figure, path: Path, dpi: int = DPI) -> Path:
    """Lay out, write ``path`` (creating its folder) and close ``fig``; returns ``path``. Saved
    with a tight bounding box, so legends placed outside the axes are kept."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path
