"""What every figure of the report shares: the Agg backend and how a figure is written."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

DPI = 120


def save_figure(fig: plt.Figure, path: Path, dpi: int = DPI) -> Path:
    """Lay out, write ``path`` (creating its folder) and close ``fig``; returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
