"""The ZMP admittance of the pelvis in double support (``zmp_adm_gain``).

In double support both feet are held where they landed and P1 tracks the legs stiffly, so the
ground's ZMP is what the body's motion makes it: by the LIPM p = c − c̈ / ω² (ω = √(g / z_c)),
and q_ref's per-foot ankle CoP loop cannot move the share of the load between the feet. Where
the measured ZMP p leaves the desired p_d (the landing bounce, the lag of the weight transfer),
a COM acceleration a moves it by −a / ω²; so the pelvis target is moved horizontally by Δ with

    Δ̈ = K ω² e − 2 ω_a Δ̇ − ω_a² Δ,    e = low-pass(p − p_d, ``zmp_adm_tau``),

in measured double support (e = 0 otherwise, and Δ returns to 0, critically damped at
ω_a = ``zmp_adm_omega``). With P1 ideal the loop cancels K / (1 + K) of a slow error; its
acceleration reaches the body through P1 (velocity fed forward, ω_n = 20 rad/s), whose lag sets
how high K can go. Each horizontal component of Δ is bounded by ``zmp_adm_max``.

Integrated semi-implicitly (Δ̇ first, then Δ) at the control step, in Python floats: a few
operations a step, outside the compiled pass (:func:`~.kernel.footholds_step` takes Δ as
``Start.shift``).
"""

from __future__ import annotations

import numpy as np

from bipedrl.balance.zmp import zmp_world


class ZmpAdmittance:
    """Δ (3,) of the module docstring, one :meth:`step` a control step."""

    def __init__(self, gain: float, omega: float, omega_a: float, tau: float, bound: float,
                 dt: float, delay: float = 0.0):
        self.gain, self.omega, self.omega_a = gain, omega, omega_a
        self.delay = int(round(delay / dt))
        self.beta = dt / (tau + dt)
        self.bound, self.dt = bound, dt
        self.reset()

    def reset(self) -> None:
        self.shift = np.zeros(3)
        """(3,) Δ, the pelvis target's horizontal move (z = 0), m."""
        self.rate = np.zeros(2)  # Δ̇, m/s
        self.err = np.zeros(2)  # the low-passed p − p_d, m
        self.age = 0  # control steps in double support

    def step(self, double: bool, corner_points: np.ndarray, f_normal: np.ndarray,
             p_d: np.ndarray) -> np.ndarray:
        """Advance Δ by one step and return it: ``double`` the measured (debounced) double
        support; ``corner_points`` (2, 4, 3) m and ``f_normal`` (2, 4) N the sole sensors;
        ``p_d`` (2,) the desired ZMP of the step before, m."""
        e = np.zeros(2)
        self.age = self.age + 1 if double else 0
        double = double and self.age > self.delay
        if double:
            p = zmp_world(corner_points, f_normal)
            if np.all(np.isfinite(p)):
                e = p - p_d
        self.err += self.beta * (e - self.err)
        if not double:
            self.err[:] = 0.0
        wa, dt = self.omega_a, self.dt
        acc = self.gain * self.omega ** 2 * self.err - 2.0 * wa * self.rate \
            - wa * wa * self.shift[:2]
        self.rate += dt * acc
        free = self.shift[:2] + dt * self.rate
        xy = np.clip(free, -self.bound, self.bound)
        self.rate[xy != free] = 0.0  # held at the bound
        self.shift[:2] = xy
        return self.shift


__all__ = ["ZmpAdmittance"]
