"""Ctrl-C and SIGTERM during a run: the first one stops the run, the rest wait for its files.

The first SIGINT or SIGTERM raises KeyboardInterrupt where the run is (the loop turns that
into status ``interrupted``). Every later one, until the run has written summary.csv, only
prints a line: a second Ctrl-C 50 ms after the first used to land inside the shutdown (the
hand-over of the last batch, the writer's close) and cut it, so summary.csv was lost (issue
14). SIGKILL (or Ctrl-\\, SIGQUIT) still ends the process at once; what then survives is in
the README's "Reliability" section.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

STOPPING = b"bipedrl: stopping; the run is finishing its files (SIGKILL ends it at once)\n"


class StopOnce:
    """Install with :meth:`install`, undo with :meth:`restore` (main thread only; elsewhere
    both do nothing, as Python delivers signals to the main thread)."""

    def __init__(self) -> None:
        self.stopping = False
        self.critical = 0  # depth of :func:`deferred` blocks
        self.pending = False  # an interrupt arrived inside one
        self._old: dict[int, Any] = {}
        self._outer: StopOnce | None = None  # the enclosing install (the CLI's), if any

    def stop(self) -> None:
        """Mark this and every enclosing install as stopping: once the run has restored the
        handler it found (the CLI's), a later Ctrl-C still only says it is stopping (seen: a
        Ctrl-C between the run's restore and the CLI's exit raised in the CLI's own handler,
        with a traceback)."""
        o: StopOnce | None = self
        while o is not None:
            o.stopping = True
            o = o._outer

    def _handler(self, signum: int, frame: Any) -> None:
        if self.stopping:
            os.write(2, STOPPING)  # async-signal-safe: no buffered I/O in a handler
            return
        if self.critical:
            self.pending = True
            return
        self.stop()
        raise KeyboardInterrupt

    def install(self) -> StopOnce:
        global _current
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
            self._outer, _current = _current, self
            if sys.unraisablehook is not _quiet_unraisable:
                _quiet_unraisable.previous = sys.unraisablehook  # type: ignore[attr-defined]
                sys.unraisablehook = _quiet_unraisable
        return self

    def restore(self) -> None:
        global _current
        if self._old:
            _current = self._outer
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()


_current: StopOnce | None = None


def _quiet_unraisable(info: Any) -> None:
    """An interrupt raised where Python cannot raise it (a weakref callback, a ``__del__``)
    is dropped by Python with an "Exception ignored" traceback; the stop it asked for stays
    marked (:meth:`StopOnce.stop`), and :func:`check` raises it at the next safe point. Seen:
    a Ctrl-C in a report's animation, swallowed that way, let the report finish with exit 0."""
    if isinstance(info.exc_value, KeyboardInterrupt):
        return
    _quiet_unraisable.previous(info)  # type: ignore[attr-defined]


_quiet_unraisable.previous = sys.__unraisablehook__  # type: ignore[attr-defined]


def check() -> None:
    """Raise KeyboardInterrupt if a stop was asked for and has not been raised through (the
    first Ctrl-C landed where Python dropped it); call it where stopping is safe."""
    if _current is not None and _current.stopping and not _current.critical:
        raise KeyboardInterrupt


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold Ctrl-C and SIGTERM until the block is done: a batch handed to the writer and the
    count of rows sent must change together, or an interrupt between the two sends the batch
    twice. Inside a run (a :class:`StopOnce` installed) the handler notes the interrupt and
    it is raised at the end of the block: this holds whichever thread the kernel delivers the
    signal to (a thread mask does not: a torch or queue thread that does not block SIGINT
    takes it, and Python still runs the handler at once in the main thread). Elsewhere the
    signals are blocked with pthread_sigmask (POSIX; a no-op where that does not exist)."""
    stop = _current
    if stop is not None and threading.current_thread() is threading.main_thread():
        stop.critical += 1
        try:
            yield
        finally:
            stop.critical -= 1
        if stop.critical == 0 and stop.pending:
            stop.pending = False
            stop.stop()
            raise KeyboardInterrupt
        return
    mask = getattr(signal, "pthread_sigmask", None)
    if mask is None:
        yield
        return
    old = mask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        mask(signal.SIG_SETMASK, old)


def interrupt_inside(e: BaseException) -> bool:
    """True when ``e`` is, or was caused by, a KeyboardInterrupt (Ctrl-C, or SIGTERM turned
    into one). A Ctrl-C that lands inside a Python callback of a compiled kernel's dispatcher
    (Numba boxes returned arrays through one) surfaces as a SystemError whose cause is the
    KeyboardInterrupt."""
    seen: set[int] = set()
    x: BaseException | None = e
    while x is not None and id(x) not in seen:
        if isinstance(x, KeyboardInterrupt):
            return True
        seen.add(id(x))
        x = x.__cause__ or x.__context__
    return False
