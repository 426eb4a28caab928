"""THE control loop: every plant (the biped, the toy) and the bench step through here.

One control period k, at 1 kHz of simulated time::

    s   = plant.sense()              the sensors (the controller's only view of the plant)
    τ   = agent.control(k, s)        reference, controller (P = P1 + P2 + K·P3), support
    τ   = agent.record(k, s, τ)      saturation, one metrics row, disturbances; Diverged on NaN
    plant.apply(τ); plant.step()     the torques held for dt
    agent.fallen(k, s)               the fall check ends the episode

Every ``FLUSH`` steps the agent hands its rows to the recorder (with SIGINT/SIGTERM held, so
a Ctrl-C cannot send a batch twice). Whatever ends the episode — its end, a fall, NaN, a
Ctrl-C or SIGTERM, an exception — the rows of the steps that ran are flushed before it
propagates; the step that was cut is not recorded.

An episode is :meth:`Loop.episode`, or the same in pieces (:meth:`Loop.start`,
:meth:`Loop.advance` by m steps at a time, :meth:`Loop.finish`: the Gymnasium env steps the
loop so, :mod:`bipedrl.envs`).

Hooks: ``clock(phase)`` is called at the start of each step (``begin``) and after each phase
(``sense``, ``control``, ``record``, ``step``, ``fallen``) when given — the bench's timing hook;
an agent learns over episodes by keeping its state between :meth:`Loop.episode` calls (the
compensator's weights persist).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from bipedrl.interrupts import deferred, interrupt_inside
from bipedrl.jit import kernel_seconds
from bipedrl.sim.base import Plant

FLUSH = 250
"""Steps per batch handed to the recorder."""


class Diverged(RuntimeError):
    """The state or a torque became NaN or infinite."""


class Agent(Protocol):
    """What drives a plant through the loop: control, recording and the fall check."""

    def control(self, k: int, s: Any) -> np.ndarray:
        """Torques for step ``k`` from the sensors ``s``."""

    def record(self, k: int, s: Any, tau: np.ndarray) -> np.ndarray:
        """Record step ``k`` and return the torques to apply (saturated); raise
        :class:`Diverged` for a non-finite state or torque."""

    def fallen(self, k: int, s: Any) -> bool:
        """True when the robot has fallen after step ``k``."""

    def flush(self, upto: int) -> None:
        """Hand the rows of steps [flushed, ``upto``) to the recorder."""


@dataclass
class EpisodeEnd:
    status: str
    """completed / fell (interruptions and divergence propagate as exceptions)."""
    fall_time: float
    """s, when the fall was detected (nan if none)."""
    steps: int
    """Control steps run."""
    loop_us: float
    """µs of wall time per control step, after the first WARMUP steps (they load kernels),
    without the time spent loading or compiling kernels; nan when no step ran after them."""


WARMUP = 2
"""Control steps before the loop clock starts: the first compiles or loads the loop's kernels
(a cold cache), the second is the first of q_ref's compiled step (its first step is numpy;
loading that kernel's cache took 25–30 ms, 8–10 µs a step of a 3 s hybrid run, measured in
stop 22). Kernels first called later (GARIC's first tick, P3's first touch-down) load inside
the loop, but the clock leaves out the time spent loading or compiling them
(:func:`bipedrl.jit.kernel_seconds`)."""


class Loop:
    """Steps ``plant`` with ``agent``; ``loop_us`` holds the µs per step of the last episode,
    also when it was cut short."""

    def __init__(self, plant: Plant, agent: Agent, clock: Callable[[str], None] | None = None,
                 progress: Callable[[int], None] | None = None):
        self.plant = plant
        self.agent = agent
        self.clock = clock
        self.progress = progress
        self.loop_us = math.nan

    def episode(self, n: int) -> EpisodeEnd:
        """Run ``n`` control steps (fewer if the robot falls)."""
        self.start(n)
        try:
            self.advance(n)
        finally:
            self._stop_clock()
        return self.finish()

    # --- the same episode in pieces: start, advance by m steps (the Gymnasium env), finish ---
    def start(self, n: int) -> None:
        """Begin an episode of at most ``n`` control steps (:meth:`advance` runs them)."""
        self._n = n
        self._k = 0  # the step being run (after the last: the last one run)
        self._next = 0  # the next step to run
        self.end: EpisodeEnd | None = None  # set when the episode is over (end or fall)
        self._end = EpisodeEnd("completed", math.nan, n, math.nan)
        self._t_loop = time.perf_counter()
        self._jit0 = kernel_seconds()  # the clock leaves out kernel compiles and cache loads
        self._clock_on = True

    def advance(self, m: int) -> bool:
        """Run the next ``m`` control steps of the episode (fewer at its end or a fall);
        True when the episode is over. Exceptions propagate as from :meth:`episode` (the rows
        of the steps that ran flushed)."""
        plant, agent, clock = self.plant, self.agent, self.clock
        n, end = self._n, self._end
        k = self._k
        try:
            for k in range(self._next, min(self._next + m, n)):
                if clock is not None:
                    clock("begin")
                s = plant.sense()
                if clock is not None:
                    clock("sense")
                tau = agent.control(k, s)
                if clock is not None:
                    clock("control")
                tau = agent.record(k, s, tau)
                if clock is not None:
                    clock("record")
                plant.apply(tau)
                plant.step()
                if clock is not None:
                    clock("step")
                fell = agent.fallen(k, s)
                if clock is not None:
                    clock("fallen")
                if fell:
                    self._end = end = EpisodeEnd("fell", s.t, k + 1, math.nan)
                    break
                if k == WARMUP - 1:  # the loop clock starts after the first steps, which
                    self._t_loop = time.perf_counter()  # compile or load the kernels (once)
                    self._jit0 = kernel_seconds()
                if (k + 1) % FLUSH == 0:
                    with deferred():  # a Ctrl-C here would send the batch twice (seen)
                        agent.flush(k + 1)
                    if self.progress is not None:
                        self.progress(FLUSH)
        except (KeyboardInterrupt, Diverged):
            self._k = k
            agent.flush(k)  # the step that was cut is not recorded
            raise
        except BaseException as e:
            self._k = k
            if not interrupt_inside(e):
                raise
            agent.flush(k)
            raise KeyboardInterrupt from e
        self._k = k
        self._next = k + 1
        if end.status == "fell" or self._next >= n:
            self.end = end
        return self.end is not None

    @property
    def next_step(self) -> int:
        """The episode's next control step (= the steps run so far, when none was cut)."""
        return self._next

    @property
    def last_step(self) -> int:
        """The last control step run, or the one an exception cut (not recorded)."""
        return self._k

    def _stop_clock(self) -> None:
        """``loop_us``: µs per step after the WARMUP steps, also when the episode was cut (k
        steps done); empty when no step ran after them (a time per step would be invented)."""
        if not self._clock_on:
            return
        self._clock_on = False
        end, k, n = self._end, self._k, self._n
        steps = end.steps if end.status == "fell" or k == n - 1 else k
        wall = time.perf_counter() - self._t_loop - (kernel_seconds() - self._jit0)
        self.loop_us = 1e6 * wall / (steps - WARMUP) if steps > WARMUP else math.nan

    def finish(self) -> EpisodeEnd:
        """Close the episode (its last rows to the recorder) and say how it ended."""
        self._stop_clock()
        end = self._end
        end.loop_us = self.loop_us
        self.agent.flush(end.steps)
        return end
