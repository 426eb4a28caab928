"""Side by side: the same runs on PyBullet and MuJoCo (issue 29), from their run folders.

    python scripts/compare_engines.py <pybullet run folder> <mujoco run folder> [...pairs]
    python scripts/compare_engines.py --sweep <pybullet sweep folder> <mujoco sweep folder>

Prints the tables of :mod:`bipedrl.report.engines` (``bipedrl paper`` writes the same into
docs/results.md): per pair, status, ZMP error RMS, the touch-downs matched and the largest
differences over time of the ZMP, the COM and the sole forces; with ``--sweep``, the jobs of two
sweeps matched by (γ1, γ2, seed) and those whose outcome differs.
"""

from __future__ import annotations

import sys
from pathlib import Path

from bipedrl.report.engines import runs_markdown, sweeps_markdown


def main(argv: list[str]) -> None:
    if argv[:1] == ["--sweep"] and len(argv) == 3:
        print(sweeps_markdown(Path(argv[1]), Path(argv[2])))
        return
    if not argv or len(argv) % 2:
        print(__doc__)
        raise SystemExit(2)
    pairs = [(Path(argv[i]).name, Path(argv[i]), Path(argv[i + 1]))
             for i in range(0, len(argv), 2)]
    print(runs_markdown(pairs))


if __name__ == "__main__":
    main(sys.argv[1:])
