"""Footstep timeline, swing-foot trajectories and the planned ZMP of a walk on flat ground.

A walk of n steps from standing to standing:

    stand | start transfer (DS) | SS_1 DS_1 | SS_2 DS_2 | ... | SS_n | stop transfer (DS) | stand

Every step lands the swing foot at ``x_support + l`` (so the feet are ``l`` apart at
heel strike) except the last, which lands beside the support foot. The feet stay
flat (sole parallel to the ground, yaw 0).

Planned ZMP (no step-shaped reference): each foot has a ZMP point ``a`` (its sole
origin + ``zmp_offset_x`` forward); with the left-foot weight w_L(t) ∈ [0, 1]

    p_ref(t) = w_L a_L + (1 − w_L) a_R,

w_L constant in single support and a C² quintic blend in double support. The same
w_L splits the nominal ground wrench between the feet (see ``reactions``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bipedrl.gait.config import GaitConfig
from bipedrl.robot.joints import other


def smoothstep5(s: np.ndarray) -> np.ndarray:
    """Quintic blend 10s³ − 15s⁴ + 6s⁵ on [0, 1] (zero velocity and acceleration at the ends)."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s)


def swing_height(s: np.ndarray, clearance: float, landing_velocity: float,
                 t_single: float) -> np.ndarray:
    """Swing-foot sole height z(s), s = phase of single support in [0, 1], m.

    z = c·64 s³(1−s)³ + v_l T_ss s³(1−s): lifts off with zero velocity and acceleration,
    touches down with downward velocity v_l; c is set so that max z = clearance.
    Both terms are ≥ 0 on [0, 1], so the foot never goes below the ground.
    """
    g_term = landing_velocity * t_single
    grid = np.linspace(0.0, 1.0, 2001)
    bump = 64.0 * grid**3 * (1 - grid) ** 3
    land = g_term * grid**3 * (1 - grid)
    lo, hi = 0.0, clearance
    for _ in range(60):  # bisection on c: max(c·bump + land) = clearance
        c = 0.5 * (lo + hi)
        lo, hi = (c, hi) if np.max(c * bump + land) < clearance else (lo, c)
    c = 0.5 * (lo + hi)
    s = np.clip(s, 0.0, 1.0)
    return c * 64.0 * s**3 * (1 - s) ** 3 + g_term * s**3 * (1 - s)


@dataclass(frozen=True)
class Segment:
    """One phase of the timeline. Times in s, positions in m."""

    t0: float
    t1: float
    kind: str  # "stand" | "transfer" | "single"
    support: str  # "left" | "right" | "double"
    swing: str  # swing / landing foot, or "none"
    w_from: float  # left-foot weight at t0
    w_to: float  # left-foot weight at t1
    swing_from: float = 0.0  # x of the swing foot's sole origin at lift-off
    swing_to: float = 0.0  # x at touch-down


@dataclass(frozen=True)
class FootstepPlan:
    """The timeline of a walk and functions of time derived from it."""

    cfg: GaitConfig
    segments: tuple[Segment, ...]
    foot_y: tuple[float, float]  # y of the [left, right] sole origins, m

    @property
    def duration(self) -> float:
        return self.segments[-1].t1

    def _index(self, t: np.ndarray) -> np.ndarray:
        starts = np.array([s.t0 for s in self.segments])
        return np.clip(np.searchsorted(starts, t + 1e-9, side="right") - 1, 0,
                       len(self.segments) - 1)

    def left_weight(self, t: np.ndarray) -> np.ndarray:
        """w_L(t) (M,): share of the ground reaction carried by the left foot."""
        t = np.asarray(t, dtype=float)
        idx = self._index(t)
        w = np.empty_like(t)
        for i, seg in enumerate(self.segments):
            m = idx == i
            s = (t[m] - seg.t0) / (seg.t1 - seg.t0)
            w[m] = seg.w_from + (seg.w_to - seg.w_from) * smoothstep5(s)
        return w

    def feet(self, t: np.ndarray) -> np.ndarray:
        """(M, 2, 3) sole-origin positions of [left, right] at times ``t``, m."""
        t = np.asarray(t, dtype=float)
        cfg = self.cfg
        out = np.zeros((t.shape[0], 2, 3))
        out[:, 0, 1], out[:, 1, 1] = self.foot_y
        for f, side in enumerate(("left", "right")):
            x = np.zeros_like(t)
            for seg in self.segments:
                if seg.kind != "single" or seg.swing != side:
                    continue
                s = (t - seg.t0) / (seg.t1 - seg.t0)
                inside = (s >= 0.0) & (s < 1.0)
                after = s >= 1.0
                x[after] = seg.swing_to
                x[inside] = seg.swing_from + (seg.swing_to - seg.swing_from) * smoothstep5(
                    s[inside])
                out[inside, f, 2] = swing_height(s[inside], cfg.clearance,
                                                 cfg.landing_velocity, cfg.t_single)
            out[:, f, 0] = x
        return out

    def zmp_points(self, feet: np.ndarray) -> np.ndarray:
        """(M, 2, 2) planned ZMP point a of each foot from sole positions (M, 2, 3)."""
        return feet[..., :2] + np.array([self.cfg.zmp_offset_x, 0.0])

    def zmp_ref(self, t: np.ndarray) -> np.ndarray:
        """Planned ZMP p_ref(t) (M, 2), m."""
        a = self.zmp_points(self.feet(t))
        w = self.left_weight(t)[:, None]
        return w * a[:, 0] + (1.0 - w) * a[:, 1]

    def labels(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(support (M,), swing (M,)) labels: support "left"|"right"|"double",
        swing = the swing / landing foot or "none"."""
        idx = self._index(np.asarray(t, dtype=float))
        sup = np.array([s.support for s in self.segments], dtype=object)[idx]
        swi = np.array([s.swing for s in self.segments], dtype=object)[idx]
        return sup.astype(str), swi.astype(str)

    def single_segments(self) -> list[Segment]:
        return [s for s in self.segments if s.kind == "single"]


def walk_plan(cfg: GaitConfig, n_steps: int, first_swing: str) -> FootstepPlan:
    """Timeline of a walk of ``n_steps`` starting with ``first_swing`` as the swing foot."""
    l = cfg.step_length
    segs: list[Segment] = []
    t = 0.0
    w_of = {"left": 1.0, "right": 0.0}

    def add(dur: float, **kw) -> None:
        nonlocal t
        segs.append(Segment(t0=t, t1=t + dur, **kw))
        t = round(t + dur, 9)

    add(cfg.t_stand, kind="stand", support="double", swing="none", w_from=0.5, w_to=0.5)
    support = other(first_swing)  # type: ignore[arg-type]
    add(cfg.t_start, kind="transfer", support="double", swing="none", w_from=0.5,
        w_to=w_of[support])
    x = {"left": 0.0, "right": 0.0}
    for k in range(1, n_steps + 1):
        swing = other(support)  # type: ignore[arg-type]
        target = x[support] + (l if k < n_steps else 0.0)
        add(cfg.t_single, kind="single", support=support, swing=swing,
            w_from=w_of[support], w_to=w_of[support], swing_from=x[swing], swing_to=target)
        x[swing] = target
        if k < n_steps:
            add(cfg.t_double, kind="transfer", support="double", swing=swing,
                w_from=w_of[support], w_to=w_of[swing])
            support = swing
        else:
            add(cfg.t_stop, kind="transfer", support="double", swing=swing,
                w_from=w_of[support], w_to=0.5)
    add(cfg.t_settle, kind="stand", support="double", swing="none",
        w_from=0.5, w_to=0.5)
    half = cfg.foot_spacing / 2
    return FootstepPlan(cfg, tuple(segs), (half, -half))


