"""The gait clock (phases by contact, issue 27): driven by synthetic contact events, no
simulation. The plan here is a walk's timeline in samples of 1 ms: stand, then swings of the
right and left foot with double supports between them."""

from __future__ import annotations

import numpy as np
import pytest

from bipedrl.gait.clock import LIFTOFF, TOUCHDOWN, PhaseClock, PhaseClockConfig, plan_events

DT = 0.001
DEBOUNCE = 3
OFF = 20.0
STAND, SWING, DOUBLE = 200, 600, 150  # samples
N_STEPS = 4


def _plan() -> tuple[np.ndarray, np.ndarray]:
    """(swing_nom (N,), F0_sum (N, 2)): stand, then N_STEPS swings (right first), a double
    support after each; the nominal load moves linearly over each double support."""
    sw, F = [np.full(STAND, -1)], [np.full((STAND, 2), 400.0)]
    foot = 1
    for _ in range(N_STEPS):
        sw.append(np.full(SWING, foot))
        f = np.zeros((SWING, 2))
        f[:, 1 - foot] = 800.0
        F.append(f)
        sw.append(np.full(DOUBLE, -1))
        s = np.linspace(0.0, 1.0, DOUBLE)
        f = np.zeros((DOUBLE, 2))
        f[:, foot], f[:, 1 - foot] = 800.0 * s, 800.0 * (1.0 - s)
        F.append(f)
        foot = 1 - foot
    return np.concatenate(sw), np.concatenate(F)


SW, F0 = _plan()
EVENTS = plan_events(SW, F0, OFF, DEBOUNCE)


def _on_time_contacts() -> np.ndarray:
    """(N, 2) debounced contacts that report every event of the plan at its expected sample."""
    c = np.ones((SW.shape[0], 2), dtype=bool)
    for e in EVENTS:  # from the event on, the foot is (touch-down) / is not (lift-off) in contact
        c[e.sample:, e.foot] = e.kind == TOUCHDOWN
    return c


def _drive(clock: PhaseClock, contacts: np.ndarray) -> np.ndarray:
    """(N,) the plan sample of each control step, the contacts of step n read at step n + 1."""
    clock.reset()
    k = np.zeros(contacts.shape[0], dtype=int)
    for n in range(1, contacts.shape[0]):
        k[n] = clock.advance(contacts[n - 1])
    return k


def _clock(**kw) -> PhaseClock:
    """The clock without a tolerance (every event moves the plan; its own test below)."""
    kw.setdefault("tolerance", 0.0)
    return PhaseClock(EVENTS, DT, PhaseClockConfig(on=True, **kw))


def _events_of(kind: int, foot: int | None = None) -> list[int]:
    return [e.sample for e in EVENTS if e.kind == kind and (foot is None or e.foot == foot)]


def test_events_of_the_plan():
    """A touch-down at each swing's end (+ debounce − 1), a lift-off where the nominal load of
    the foot that will swing drops below ``off`` (+ debounce − 1), in time order."""
    td = _events_of(TOUCHDOWN)
    ends = [STAND + SWING + i * (SWING + DOUBLE) for i in range(N_STEPS)]
    assert td == [e + DEBOUNCE - 1 for e in ends]
    lo = _events_of(LIFTOFF)
    assert len(lo) == N_STEPS
    for s, e in zip(lo[1:], ends[:-1], strict=True):  # load 800 (1 − s) < 20 N from s > 0.975
        assert e + DOUBLE - 5 <= s - (DEBOUNCE - 1) < e + DOUBLE
    assert [e.sample for e in EVENTS] == sorted(e.sample for e in EVENTS)


def test_on_time_contacts_keep_the_clock():
    """Every event at its expected sample: τ = t at every step (and with the clock's waits
    and gains at their largest)."""
    c = _on_time_contacts()
    n = np.arange(c.shape[0])
    for kw in ({}, {"liftoff_late_max": 0.1, "liftoff_early_max": 0.05}):
        np.testing.assert_array_equal(_drive(_clock(**kw), c), n)


@pytest.mark.parametrize("late_ms", [1, 40])
def test_late_touchdown_moves_the_next_phase(late_ms):
    """A touch-down reported ``late_ms`` late: the plan waits at the swing's end, so every
    later phase (the next lift-off's sample, the next touch-down) is reached ``late_ms``
    later; before it, τ = t."""
    c = _on_time_contacts()
    td = _events_of(TOUCHDOWN)[1]  # the second touch-down (left foot)
    c[td:td + late_ms, 0] = False
    k = _drive(_clock(), c)
    n = np.arange(c.shape[0])
    np.testing.assert_array_equal(k[:td + 1], n[:td + 1])
    np.testing.assert_array_equal(k[td:td + late_ms + 1], td)  # held at the swing's end
    # every later sample of the plan is reached late_ms later (the later events on time
    # relative to the plan: the contacts shifted with it)
    c2 = _on_time_contacts()
    c2 = np.vstack([c2[:td], np.repeat(c2[td - 1:td], late_ms, axis=0), c2[td:-late_ms]])
    k2 = _drive(_clock(), c2)
    np.testing.assert_array_equal(k2[td + late_ms:], n[td:-late_ms])
    nxt = _events_of(TOUCHDOWN)[2]
    assert int(np.argmax(k2 >= nxt)) - nxt == late_ms


def test_late_touchdown_bounded():
    """A foot that never lands: the plan waits ``touchdown_late_max`` and then moves on as
    by the clock (up to that foot's next touch-down, where it waits again)."""
    c = _on_time_contacts()
    td, nxt = _events_of(TOUCHDOWN, foot=0)[:2]
    c[td:, 0] = False  # the left foot never lands again
    for late_max in (0.0, 0.025, 0.1):
        k = _drive(_clock(touchdown_late_max=late_max, touchdown_early_max=0.0), c)
        wait = int(round(late_max / DT))
        assert np.sum(k == td) == wait + 1
        np.testing.assert_array_equal(k[td + wait:nxt + wait], np.arange(td, nxt))


@pytest.mark.parametrize("early_ms", [10, 40])
def test_early_touchdown_jumps_within_bounds(early_ms):
    """A touch-down reported ``early_ms`` early: τ jumps to the swing's end (once within
    ``touchdown_early_max``); earlier than that bound, the clock runs on (τ = t)."""
    c = _on_time_contacts()
    td = _events_of(TOUCHDOWN)[1]
    c[td - early_ms:td, 0] = True
    n = np.arange(c.shape[0])
    k = _drive(_clock(touchdown_early_max=0.05), c)
    e = td - early_ms  # the step whose contacts report it; the next step reads them
    np.testing.assert_array_equal(k[:e + 1], n[:e + 1])
    assert k[e + 1] == td + 1  # the jump: the plan at the sample after the event's
    nxt = _events_of(TOUCHDOWN)[2]  # until the next touch-down (on time in t: the plan waits)
    np.testing.assert_array_equal(k[e + 1:nxt - early_ms + 1] - n[e + 1:nxt - early_ms + 1],
                                  early_ms)
    np.testing.assert_array_equal(k[nxt:], n[nxt:])
    k = _drive(_clock(touchdown_early_max=(early_ms - 1) * DT), c)
    np.testing.assert_array_equal(k, n)  # too early for the bound: not taken
    k = _drive(_clock(touchdown_early_max=0.05, gain_rate=1.0), c)  # gained at 2x speed
    assert np.all(np.diff(k) <= 2) and k[nxt - early_ms] - n[nxt - early_ms] == early_ms
    assert k[e + early_ms] == td + early_ms and k[e + early_ms + 1] == td + early_ms + 1


def test_late_liftoff_waits_only_when_on():
    """A foot still in contact at its lift-off: the plan waits for it only with
    ``liftoff_late_max`` > 0 (default 0), at most that long."""
    c = _on_time_contacts()
    lo = _events_of(LIFTOFF, foot=0)[0]
    c[lo:lo + 30, 0] = True
    n = np.arange(c.shape[0])
    np.testing.assert_array_equal(_drive(_clock(), c), n)
    k = _drive(_clock(liftoff_late_max=0.02), c)
    assert np.sum(k == lo) == 21 and k[lo + 40] - n[lo + 40] == -20
    k = _drive(_clock(liftoff_late_max=0.1), c)
    assert np.sum(k == lo) == 31 and k[lo + 40] - n[lo + 40] == -30


def test_shift_reports_tau_minus_t():
    c = _on_time_contacts()
    td = _events_of(TOUCHDOWN)[1]
    c[td:td + 40, 0] = False
    clock = _clock()
    _drive(clock, c[:td + 60])  # 20 ms after the late touch-down
    assert clock.shift == pytest.approx(-0.040)


def test_tolerance_and_max_shift():
    """An event within ``tolerance`` moves nothing; one outside it moves the plan by how far it
    is outside; |τ − t| never exceeds ``max_shift``."""
    td = _events_of(TOUCHDOWN)[1]
    n = np.arange(SW.shape[0])
    for off_ms in (-15, 15):  # 15 ms early / late, within 20 ms
        c = _on_time_contacts()
        if off_ms < 0:
            c[td + off_ms:td, 0] = True
        else:
            c[td:td + off_ms, 0] = False
        np.testing.assert_array_equal(_drive(_clock(tolerance=0.02), c), n)
    c = _on_time_contacts()
    c[td:td + 50, 0] = False  # 50 ms late: 30 outside the tolerance
    k = _drive(_clock(tolerance=0.02), c)
    assert k[td + 60] - n[td + 60] == -30
    k = _drive(_clock(tolerance=0.02, max_shift=0.01), c)
    assert k[td + 60] - n[td + 60] == -10
    c = _on_time_contacts()
    c[td - 40:td, 0] = True  # 40 ms early: 20 outside
    k = _drive(_clock(tolerance=0.02), c)
    assert k[td + 5] - n[td + 5] == 20
    k = _drive(_clock(tolerance=0.02, max_shift=0.01), c)
    assert k[td + 5] - n[td + 5] == 10
