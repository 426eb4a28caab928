"""The gait clock: the plan's time τ driven by the sensed contacts (issue 27, phases by contact).

The nominal gait is a plan of time; by the clock (τ = t) a foot that lands late keeps
descending while the plan moves on into the weight transfer, and one that lands early waits
in the air-phase of the plan. The gait clock warps the plan's time instead: τ advances with t
(dτ/dt = 1), but each phase change of the plan waits for its sensed event, within bounds:

* the **events**: the end of a swing of foot i (its touch-down) and the start of one (its
  lift-off), expected when the debounced contact of an on-time foot reports them — a
  touch-down ``debounce`` − 1 samples after the swing's end (the foot lands with the plan's
  landing velocity and the strike passes ``on`` at once; measured on the flat walk: 2 ms after
  the nominal touch-down, on 8 of its 10, 3 ms on the others), a lift-off ``debounce`` − 1
  samples after the nominal load of the foot drops below ``off`` (the trailing foot unloads
  before the swing starts: 17–19 ms before the nominal lift-off on the flat walk);
* **late**: τ reaches an event's expected sample + ``tolerance`` and the foot is not yet there
  (not in contact for a touch-down, still in contact for a lift-off): τ holds at that sample
  until the event is sensed, at most ``*_late_max`` (then the plan moves on as by the clock);
* **early**: the event is sensed more than ``tolerance`` and at most ``tolerance`` +
  ``*_early_max`` before its expected sample: τ gains the part outside the tolerance (at once,
  or at ``gain_rate`` s of plan per s); an event sensed earlier than that is not taken for
  this one (a scuff in mid-swing, a bounce);
* |τ − t| stays within ``max_shift`` (no hold, no gain beyond it);
* the shift carries over to the rest of the plan: a touch-down 40 ms late moves every later
  phase by 40 ms. With on-time events τ = t to the sample.

The clock reads the debounced contacts of the step before (q_ref's detector,
:class:`~bipedrl.balance.support.DebouncedContact`): one control step of latency. τ is held
in plan samples (``dt``); :meth:`PhaseClock.advance` returns the plan sample of this step.
q_ref and the nominal references (q0, q̇0, q̈0, 0_zmp, F0) are read at that sample instead of
at t.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

TOUCHDOWN, LIFTOFF = 0, 1
"""Kinds of the plan's events."""


@dataclass
class PhaseClockConfig:
    """Phases by contact (``controller.stabilizer.clock.*``): bounds on how far a phase may
    stretch (an event late) or shrink (early). Times in s."""

    on: bool = False
    """Drive the plan's time by the sensed touch-downs and lift-offs (off: τ = t). Off by
    default, measured (``hybrid``, seed 0 unless said): on ``robust_slopes`` (seeds 0–2) the
    same 86 of 105 walks stand as without (the clock moved the plan in one walk, the (5°, −3°)
    seed 1 that falls either way); ``flat_walk`` and ``slope_walk`` identical to the bit (every
    event within ``tolerance``); the 2 cm pit under the 4th footstep falls at 7.41 s (7.36 s
    without), the 2 cm block at 7.42 s (7.84 s without): a foot 2 cm off its plane lands
    130–160 ms late or early, beyond what the plan may wait or gain, and what throws the walk
    there is the landing itself (a 4.5 kN strike in the pit)."""
    touchdown_late_max: float = 0.1
    """At most this long the plan waits at the end of a swing for a late touch-down, s."""
    touchdown_early_max: float = 0.05
    """A touch-down sensed at most this long before its time moves the plan to it, s (0: an
    early touch-down is not used)."""
    liftoff_late_max: float = 0.0
    """At most this long the plan waits at the start of a swing for a late lift-off, s (0:
    off; the first lift-off of the flat walk is sensed 120 ms after its nominal load drops
    below ``off``, the steady ones 1–4 ms: a lift-off is mostly the plan's own doing)."""
    liftoff_early_max: float = 0.0
    """A lift-off sensed at most this long before its time moves the plan to it, s (0: off)."""
    gain_rate: float = 0.0
    """Plan time gained per second of t while catching up with an early event, s/s (0: at
    once, a jump of the plan)."""
    tolerance: float = 0.02
    """An event within this of its expected time moves nothing; one outside it moves the plan
    by how far it is outside, s. (0: the 3° and 5° downhill walks land 4–15 ms early on
    every step, and each early touch-down taken shortened the next step: the plan ran 83 ms
    ahead by the 8th step and the (−5°, 0°) walk fell.)"""
    max_shift: float = 0.1
    """Bound on |τ − t|, the plan's total lead or lag, s."""


class Event(NamedTuple):
    """An event of the plan: foot ``foot`` (0 left, 1 right) lands or lifts (``kind``), its
    debounced report expected at plan sample ``sample``."""

    sample: int
    foot: int
    kind: int


def plan_events(swing_nom: np.ndarray, F0_sum: np.ndarray, off: float,
                debounce: int) -> list[Event]:
    """The touch-downs and lift-offs of a plan (module docstring), in time order.
    ``swing_nom`` (N,) the nominal swing foot per sample (0 left, 1 right, −1 none);
    ``F0_sum`` (N, 2) the nominal load of each foot, N; ``off`` the lift-off threshold, N;
    ``debounce`` the detector's debounce, samples."""
    sw = np.asarray(swing_nom)
    out: list[Event] = []
    for k in range(1, sw.shape[0]):
        a, b = int(sw[k - 1]), int(sw[k])
        if a == b:
            continue
        if a >= 0:  # the swing of a ends: its touch-down
            out.append(Event(k + debounce - 1, a, TOUCHDOWN))
        if b >= 0:  # the swing of b starts: its lift-off, once its nominal load is below off
            j = k
            while j > 0 and F0_sum[j - 1, b] < off:
                j -= 1
            out.append(Event(min(j, k) + debounce - 1, b, LIFTOFF))
    out.sort(key=lambda e: e.sample)
    return out


class PhaseClock:
    """τ of the plan (module docstring) from the debounced contacts, one control step at a
    time, in plan samples of ``dt`` s."""

    def __init__(self, events: list[Event], dt: float, cfg: PhaseClockConfig):
        self.events = events
        self.cfg = cfg
        self.dt = dt
        n = lambda s: int(round(s / dt))  # noqa: E731
        self._late = (n(cfg.touchdown_late_max), n(cfg.liftoff_late_max))  # by kind, samples
        self._early = (n(cfg.touchdown_early_max), n(cfg.liftoff_early_max))
        self._rate = cfg.gain_rate
        self._tol = n(cfg.tolerance)
        self._max = n(cfg.max_shift)
        self.reset()

    def reset(self) -> None:
        self.tau = 0.0  # plan time in samples
        self.k = 0  # the plan sample of this step
        self._j = 0  # the next event waited for
        self._held = 0  # samples held at it
        self._gain = 0.0  # plan samples still to gain (early events)
        self._prev: np.ndarray | None = None  # the contacts of the step before
        self.shift = 0.0
        """τ − t, s (negative: the plan is behind the clock)."""
        self._n = 0

    def advance(self, contact: np.ndarray) -> int:
        """The plan sample of the next control step from ``contact`` (2,) of this one (the
        debounced contacts after this step's sensing); the first call after :meth:`reset` is
        the second control step's."""
        c0, c1 = bool(contact[0]), bool(contact[1])
        prev = self._prev if self._prev is not None else (c0, c1)
        now = (c0, c1)
        self._prev = now  # type: ignore[assignment]
        self._n += 1
        ev = self.events[self._j] if self._j < len(self.events) else None
        if ev is not None:
            i = ev.foot
            sensed = (now[i] and not prev[i]) if ev.kind == TOUCHDOWN else \
                (prev[i] and not now[i])
            early = ev.sample - self._tol - self.k  # samples outside the tolerance
            if sensed and early <= self._early[ev.kind]:
                lead = self.tau + 1.0 - self._n  # τ − t after a plain step, samples
                self._gain += max(min(early, self._max - lead - self._gain), 0)
                self._next_event()
                ev = None
        step = 1.0
        if self._gain > 0.0:
            g = self._gain if self._rate <= 0.0 else min(self._gain, self._rate)
            step += g
            self._gain -= g
        if ev is not None and self.k == ev.sample + self._tol:
            there = now[ev.foot] if ev.kind == TOUCHDOWN else not now[ev.foot]
            lag = self._n - self.tau  # t − τ after a hold, samples
            if not there and self._held < self._late[ev.kind] and lag <= self._max:
                self._held += 1
                step = 0.0
        self.tau += step
        self.k = int(round(self.tau))
        while self._j < len(self.events) and self.k > self.events[self._j].sample + self._tol:
            self._next_event()  # passed: reached in time, or its wait is over
        self.shift = (self.tau - self._n) * self.dt
        return self.k

    def _next_event(self) -> None:
        self._j += 1
        self._held = 0


__all__ = ["LIFTOFF", "TOUCHDOWN", "Event", "PhaseClock", "PhaseClockConfig", "plan_events"]
