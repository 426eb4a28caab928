"""Progress bars for long work (issue 30): runs, gait planning, episodes, reports, the GIF.

One place decides whether a bar is drawn: only when stderr is a terminal (a pipe, a log file
or a sweep's job gets none), through tqdm. A terminal that reports no width (a bare
pseudo-terminal) gets 80 × 24: tqdm would hide the bar.
"""

from __future__ import annotations

import shutil
import sys
from typing import Any


def on_terminal() -> bool:
    return sys.stderr.isatty()


def bar(**kw: Any):
    """A ``tqdm`` bar on stderr (``leave=False``), disabled when stderr is not a terminal;
    ``kw`` go to tqdm."""
    from tqdm import tqdm

    kw.setdefault("leave", False)
    kw.setdefault("disable", not on_terminal())
    if not kw["disable"]:  # 80 × 24 where the terminal says 0 × 0 (tqdm then hides the bar)
        size = shutil.get_terminal_size()
        kw.setdefault("ncols", size.columns)
        kw.setdefault("nrows", size.lines)
    return tqdm(file=sys.stderr, **kw)
