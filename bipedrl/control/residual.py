"""A learned residual on q_ref (the modern P2, issue 28): bounded offsets of q_ref's outputs.

The footholds q_ref (:class:`bipedrl.control.qref.FootholdQRef`, through the
:class:`~bipedrl.control.base.QRef` protocol) leaves each control step with a Reference
(q_ref, q̇_ref, q̈_ref) and the desired ZMP p_d that P2 regulates the ZMP to
(:class:`~bipedrl.control.p2_gate.GatedCompensator`). The residual adds, after q_ref's step
and before P1 / P2 read them (:meth:`bipedrl.control.hybrid.HybridController.torques`):

    p_d      += o[0:2]                                   m    (P2's target ZMP, world x, y)
    q_ref[j] += o[2 + i],  q̇_ref[j] += d/dt o[2 + i]     rad  (ankle pitch, roll of left, right)

with o the action u = a ⊙ scale low-passed, o ← o + β (u − o), β = dt / (tau + dt), so that a
policy that changes its action at 50 Hz does not step P1's reference. The action a ∈ [−1, 1]⁶
(:data:`ACTION_NAMES`) is held for ``period`` control steps (20 = a 50 Hz policy at 1 kHz):
set from outside (the Gymnasium env, :mod:`bipedrl.envs`) or by a policy evaluated here in
numpy (:class:`NumpyPolicy`, the ``hybrid_residual`` mix). While u and o are exactly zero the
Reference is returned untouched: zero action is ``hybrid`` to the bit.

The observation (:data:`OBS_NAMES`, scaled by :data:`OBS_SCALES`, clipped to ±``OBS_CLIP``)
is taken at the last control step of each period, from :class:`~bipedrl.state.State` and q_ref's
own quantities only (p_d, 0_zmp at the footholds, the DCM error, the debounced contacts, the
ankle corrections) and the nominal phase: never the simulator.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from dataclasses import dataclass

import numpy as np

from bipedrl.control.base import QRef
from bipedrl.jit import kernel
from bipedrl.state import Reference, State

ACTION_NAMES = ("pd_x", "pd_y", "ankle_pitch_left", "ankle_roll_left", "ankle_pitch_right",
                "ankle_roll_right")
"""The residual's action, each in [−1, 1] (times ``pd_max`` m or ``ankle_max`` rad)."""

ANKLES = (4, 5, 10, 11)
"""URDF indices of the ankle pitch, roll of the left, then the right leg (ACTION_NAMES 2..5)."""

OBS_NAMES = (
    "zmp_minus_pd_x", "zmp_minus_pd_y",      # measured ZMP − p_d (m)
    "zmp_err_x", "zmp_err_y",                # measured ZMP − 0_zmp at the footholds (m)
    "dcm_err_x", "dcm_err_y",                # ξ − ξ0, q_ref's DCM error (m)
    "pelvis_roll", "pelvis_pitch",           # rad (world)
    "pelvis_rate_x", "pelvis_rate_y",        # rad/s (world)
    "pelvis_vel_x", "pelvis_vel_y",          # m/s (world)
    "fz_left", "fz_right",                   # sole normal force (N)
    "contact_left", "contact_right",         # q_ref's debounced contact (0/1)
    "phase_left", "phase_right", "phase_double",  # nominal support (one-hot)
    "phase_progress",                        # time in the nominal phase / its length (0..1)
    "ankle_pitch_left", "ankle_roll_left",   # q_ref's ankle corrections (rad)
    "ankle_pitch_right", "ankle_roll_right",
    *(f"offset_{n}" for n in ACTION_NAMES),  # the residual's own low-passed offsets (÷ bound)
)
"""The observation's entries, in order."""

OBS_SCALES = np.array([0.05] * 6 + [0.1] * 2 + [1.0] * 4 + [800.0] * 2 + [1.0] * 6
                      + [0.1] * 4 + [1.0] * 6)
"""Each entry is divided by this (units as :data:`OBS_NAMES`: m, rad, rad/s, m/s, N, 1)."""

OBS_CLIP = 10.0


@dataclass
class ResidualConfig:
    """The residual policy on q_ref (:mod:`bipedrl.control.residual`). Units SI."""

    load: str = ""
    """Policy file (a stable-baselines3 ``.zip`` of ``bipedrl train``, or a bare name of one
    shipped in ``bipedrl/policies/``) evaluated in numpy each ``period``; "" = off (the
    Gymnasium env sets the action itself)."""
    period: int = 20
    """Control steps per policy step (20 at dt = 1 ms: 50 Hz)."""
    pd_max: float = 0.02
    """Bound on the offsets of p_d, m."""
    ankle_max: float = 0.005
    """Bound on the offsets of the ankle references, rad. The elastic pad moves the CoP ≈ 10 m
    per rad of foot pitch and ≈ 2.3 m per rad of roll (:mod:`bipedrl.control.qref.settings`):
    5 mrad is ≈ 50 / 12 mm of CoP. (With 0.05 rad a PPO policy exploring with σ = 0.14 of the
    bound made 70 mm of CoP noise: the training walks fell, measured.)"""
    tau: float = 0.04
    """Low-pass of the offsets, s (two policy periods: a 50 Hz action noise is not a step of
    P1's reference)."""

    def __post_init__(self) -> None:
        if self.period < 1:
            raise ValueError(f"ResidualConfig.period must be >= 1 control step, got "
                             f"{self.period}")
        for key in ("pd_max", "ankle_max", "tau"):
            if not getattr(self, key) >= 0.0:
                raise ValueError(f"ResidualConfig.{key} must be >= 0, got {getattr(self, key)}")


def phase_table(support) -> tuple[np.ndarray, np.ndarray]:
    """Per sample of a gait's nominal ``support`` (N,): (start sample, length) of the phase
    it lies in."""
    sup = np.asarray(support).astype(str)
    n = len(sup)
    start, length = np.zeros(n, np.int64), np.ones(n, np.int64)
    i = 0
    while i < n:
        j = i
        while j < n and sup[j] == sup[i]:
            j += 1
        start[i:j], length[i:j] = i, j - i
        i = j
    return start, length


def zmp_of(state: State) -> np.ndarray | None:
    """(2,) the measured ZMP (world x, y: the normal-force-weighted mean of both soles'
    corners), None without load."""
    F = np.maximum(state.sole_forces, 0.0)  # (2, 4)
    total = F.sum()
    if total < 1.0:
        return None
    return (F[:, :, None] * state.corner_points[:, :, :2]).sum(axis=(0, 1)) / total


def observe(state: State, ref: Reference, qref: QRef, k: int,
            phase: tuple[np.ndarray, np.ndarray], offsets: np.ndarray) -> np.ndarray:
    """The observation (:data:`OBS_NAMES`, scaled and clipped) at control step ``k``: from
    ``state``, q_ref's Reference ``ref`` and its own quantities (``qref``: p_d, zmp0, xi_err,
    contact, ankle), the nominal phase table of :func:`phase_table` and ``offsets`` (6,) ÷
    their bounds."""
    zmp = zmp_of(state)
    e_pd = np.zeros(2) if zmp is None else zmp - qref.p_d
    e_0 = np.zeros(2) if zmp is None else zmp - qref.zmp0
    x, y, z, w = (float(v) for v in state.base_quat)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    start, length = phase
    kk = min(k, len(start) - 1)
    sup = ref.support
    o = np.concatenate([
        e_pd, e_0, qref.xi_err, (roll, pitch), state.base_ang_vel[:2], state.base_lin_vel[:2],
        state.foot_normal_force(), np.asarray(qref.contact, float),
        (sup == "left", sup == "right", sup == "double"),
        ((k - start[kk]) / length[kk],), qref.ankle.ravel(), offsets])
    return np.clip(o / OBS_SCALES, -OBS_CLIP, OBS_CLIP)


def policy_path(load: str) -> str:
    """The file of ``controller.residual.load``: a path, or the name of a policy shipped in
    ``bipedrl/policies/`` (with or without ``.zip``)."""
    from pathlib import Path

    p = Path(load)
    if p.is_file():
        return str(p)
    shipped = Path(__file__).resolve().parent.parent / "policies" / p.name
    for cand in (shipped, shipped.with_name(shipped.name + ".zip")):
        if cand.is_file():
            return str(cand)
    raise FileNotFoundError(f"controller.residual.load={load}: no such policy file (nor in "
                            f"{shipped.parent})")


class NumpyPolicy:
    """A stable-baselines3 MLP actor in numpy (loaded once with torch, evaluated without):
    PPO's ``mlp_extractor.policy_net`` (tanh) + ``action_net``, the action clipped to ±1; or
    SAC's ``actor.latent_pi`` (ReLU) + ``actor.mu``, squashed by tanh. The deterministic action
    (the mean), as ``model.predict(obs, deterministic=True)``."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]], activation: str,
                 squash: bool):
        self.layers = layers
        self.activation = activation
        self.squash = squash

    @classmethod
    def load(cls, path: str) -> NumpyPolicy:
        import torch

        with zipfile.ZipFile(path) as z:
            sd = torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu",
                            weights_only=True)
            data = json.loads(z.read("data"))
        sac = any(k.startswith("actor.") for k in sd)
        prefix, head = ("actor.latent_pi.", "actor.mu.") if sac else \
            ("mlp_extractor.policy_net.", "action_net.")
        idx = sorted({int(k[len(prefix):].split(".")[0]) for k in sd if k.startswith(prefix)})
        layers = [(sd[f"{prefix}{i}.weight"].numpy().astype(float),
                   sd[f"{prefix}{i}.bias"].numpy().astype(float)) for i in idx]
        layers.append((sd[f"{head}weight"].numpy().astype(float),
                       sd[f"{head}bias"].numpy().astype(float)))
        # the activation: SB3's defaults (PPO tanh, SAC ReLU) unless the policy names another
        act = "relu" if sac or "ReLU" in json.dumps(data.get("policy_kwargs", {})) else "tanh"
        return cls(layers, act, squash=sac)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        h = obs
        for W, b in self.layers[:-1]:
            h = W @ h + b
            h = np.tanh(h) if self.activation == "tanh" else np.maximum(h, 0.0)
        W, b = self.layers[-1]
        a = W @ h + b
        return np.tanh(a) if self.squash else np.clip(a, -1.0, 1.0)


class Residual:
    """The residual of the module docstring: :meth:`apply` each control step after q_ref."""

    def __init__(self, cfg: ResidualConfig, gait, dt: float, policy=None):
        self.cfg = cfg
        self.dt = dt
        self.policy = policy
        self.scale = np.array([cfg.pd_max] * 2 + [cfg.ankle_max] * 4)
        self.bound = np.where(self.scale > 0.0, self.scale, 1.0)  # the observed offsets ÷ this
        self.beta = dt / (cfg.tau + dt)
        self.phase = phase_table(gait.support)
        self.reset_episode()

    def reset_episode(self) -> None:
        self.k = 0  # control steps since the episode began
        self.u = np.zeros(6)  # the held action times the bounds
        self.o = np.zeros(6)  # its low-passed offsets
        self.obs: np.ndarray | None = None  # the last period's observation
        self.active = False  # u or o non-zero

    def set_action(self, a: np.ndarray) -> None:
        """Hold the action ``a`` (6,) ∈ [−1, 1] from the next control step on."""
        a = np.clip(np.asarray(a, float), -1.0, 1.0)
        self.u = a * self.scale
        self.active = self.active or bool(np.any(self.u != 0.0))

    def apply(self, state: State, ref: Reference, qref: QRef) -> Reference:
        """``ref`` (q_ref's Reference of this step) with the offsets added in place to its
        q0, dq0 and to ``qref.p_d`` (q_ref's arrays, written whole by each of its steps); at
        the last step of a period the observation is taken (and the policy, if any, sets the
        action)."""
        if self.active:  # q_ref's arrays of this step, offset in place (QRef.reference)
            _offsets_kernel(self.o, self.u, self.beta, self.dt, ref.q0, ref.dq0, qref.p_d)
        k = self.k
        self.k += 1
        if (k + 1) % self.cfg.period == 0:
            self.obs = observe(state, ref, qref, k, self.phase, self.o / self.bound)
            if self.policy is not None:
                self.set_action(self.policy(self.obs))
        return ref


@kernel
def _offsets_kernel(o, u, beta, dt, q, qd, p_d):  # pragma: no cover - compiled
    """One step of the low-pass o ← o + β (u − o) on ``o`` (6,), and the offsets added in
    place: p_d (2,) += o[0:2], q_ref[j] += o[2 + i], q̇_ref[j] += (o − o_prev)[2 + i] / dt at
    the ankles j = ANKLES[i] of ``q``, ``qd`` (18,) (numpy form: tests/reference_kernels.py)."""
    for j in range(6):
        prev = o[j]
        o[j] += beta * (u[j] - o[j])
        if j < 2:
            p_d[j] += o[j]
        else:
            i = ANKLES[j - 2]
            q[i] += o[j]
            qd[i] += (o[j] - prev) / dt


__all__ = ["ACTION_NAMES", "OBS_NAMES", "NumpyPolicy", "Residual", "ResidualConfig", "observe"]
