"""Ctrl-C and SIGTERM during a run: the first one stops the run, the rest wait for its files.

The first SIGINT or SIGTERM raises KeyboardInterrupt where the run is (the loop turns that
into status ``interrupted``). Every later one, until the run has written summary.csv, only
prints a line: a second Ctrl-C 50 ms after the first used to land inside the shutdown (the
hand-over of the last batch, the writer's close) and cut it, so summary.csv was lost (issue
14). SIGKILL (or Ctrl-\\, SIGQUIT) still ends the process at once; what then survives is in
the README's "Reliability" section.
"""

from __future__ import annotations

import os
import signal
import threading
from typing import Any

STOPPING = b"bipedrl: stopping; the run is finishing its files (SIGKILL ends it at once)\n"


class StopOnce:
    """Install with :meth:`install`, undo with :meth:`restore` (main thread only; elsewhere
    both do nothing, as Python delivers signals to the main thread)."""

    def __init__(self) -> None:
        self.stopping = False
        self._old: dict[int, Any] = {}

    def _handler(self, signum: int, frame: Any) -> None:
        if self.stopping:
            os.write(2, STOPPING)  # async-signal-safe: no buffered I/O in a handler
            return
        self.stopping = True
        raise KeyboardInterrupt

    def install(self) -> StopOnce:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def restore(self) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()
