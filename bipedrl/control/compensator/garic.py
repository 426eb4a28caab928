"""The learning compensator of Sect. 4.2: modified GARIC actor–critic (AEN + ASN + SAM, TD(λ)).

Per learner tick t (every ``update_every`` control steps; one tick = one TD time step):

* AEN (critic, :class:`Aen`): x = (e/error_scale, R̄, 1) → hidden y = sigmoid(A x) (5 units)
  → v = B·x + C·y. A: input→hidden, B: input→output (direct links), C: hidden→output; the
  last input is the bias neuron. v estimates the discounted future *penalty* (R = 1 when the
  ZMP error exceeds its limit), so a low v is good.
* eq. 4, TD error: R̂(t+1) = R(t) + γ v(t+1) − v(t), γ = 0.9. R(t) is the mean penalty R̄ seen
  over the interval that followed tick t; positive R̂ = worse than expected.
* eq. 5–7, eligibility: accumulating traces z ← γλ z + ∂v/∂w and w ← w + β R̂ z. With one-hot
  (tabular) inputs ∂v/∂w is the indicator of the visited state, so this is exactly eq. 5–6
  (e = 1 + γλ e if visited, γλ e otherwise); eq. 7's "R̂·e" is the product that moves each
  weight. ∂v/∂B = x, ∂v/∂C = y, ∂v/∂A_ij = C_i y_i (1 − y_i) x_j: "products of R̂, a learning
  constant and the input values from the previous layer" (true gradient; GARIC's original uses
  sign(C_i) in place of C_i).
* ASN (actor, :class:`~.anfis.Anfis`): μ = P_dr recommended from ΔM.
* SAM, eq. 8: the commanded P_dr ~ N(μ, σ²) with σ = sigma_scale·(1 − exp(−|R̂|)), N·m; the
  unit-variance sample n = (P_dr − μ)/σ is drawn once per tick and held over the interval.
* actor learning (stochastic real-valued unit, R̂ a penalty):
  θ ← θ − α R̂ z_θ, z_θ ← γλ z_θ + n ⊙ ∂(μ/torque_scale)/∂θ (∂μ averaged over the interval), so
  exploration that lowered the penalty (R̂ < 0) is reinforced. With σ below 1e-9 of sigma_scale
  no exploration happened and the trace gets no new term (guard σ → 0; n is used directly, so
  nothing is divided by σ). Gradients are taken on the dimensionless output μ/torque_scale and
  dimensionless centres, so the learning constants are dimensionless.

Time order within :meth:`GaricCompensator.step` at control step k: add R(k) to the interval;
if a tick is due: TD update of the critic and the actor with R̂, new σ, new sample n; then
μ(k) = ASN(ΔM(k)) and P_dr(k) = μ(k) + σ n. The first step of an episode only starts a tick.

Episode end and fall guard (beyond the paper's text, measured on the toy of issue 6):

* :meth:`GaricCompensator.end_episode` closes the last, partial interval (before, its steps
  were dropped, so with ticks of 1 s on 2-s episodes half the data never reached the learner);
  a time-limit end bootstraps on v(x_end), a fall ends the TD chain with the terminal value
  fall_penalty/(1 − γ).
* the critic's scaled inputs are clipped to ±input_clip; the R̂ that moves the weights to
  ±td_clip; P_dr and the consequents to ±p_max (the actuator limit). Unclipped, one fall's R̂
  times the traces threw P_dr,x from 72 to 351 N·m in one tick, and the toy kept falling.

Learner settings that worked on the toy (3°/1° slope, 2-s episodes; issue 6 note): ticks of
1 s (update_every 1000: the ZMP answers an ankle torque the wrong way first and the right way
only after ≈ 0.3 s, so shorter ticks credit helpful exploration as harmful), λ = 0.9 (the
held response of a tick's sample shows in the next interval too), sigma_scale 20 N·m,
lr_actor 0.2, input_scale 200 N·m (the ANFIS output then varies gently with ΔM: its slope
dP_dr/dΔM is a feedback gain on a non-minimum-phase plant, and steep learnt slopes made the
toy oscillate and fall), the graded reinforcement, and |ZMP error| as the AEN's tracking error.

Forward passes and gradients are hand-written numpy/python and compiled kernels on the
learner's numpy arrays, updated in place, so one step costs tens of µs (`bipedrl bench`).
:meth:`GaricCompensator.state_dict` names them as a torch module would, so ``policy.pt``
(:mod:`bipedrl.recording.policyfile`) is a torch state dict; the learner never imports torch.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import asdict

import numpy as np

from bipedrl.control.compensator import kernels
from bipedrl.control.compensator.anfis import (
    MIN_GAP,
    N_IN,
    N_MF,
    N_OUT,
    Anfis,
)
from bipedrl.control.compensator.settings import GaricConfig

N_HIDDEN = 5  # AEN hidden sigmoid units (Sect. 4.2)
SIGMA_EPS = 1e-9  # relative σ below which the SAM does not explore (no actor trace term)


def sam_sigma(R_hat: float, sigma_scale: float) -> float:
    """eq. 8: σ = sigma_scale·|1 − exp(−|R̂|)|, N·m."""
    return sigma_scale * abs(1.0 - math.exp(-abs(R_hat)))


class Aen:
    """AEN critic: n_in inputs + bias → 5 sigmoid units; v = B·x + C·y (A, B, C as in GARIC)."""

    def __init__(self, n_in: int, init_std: float, rng: np.random.Generator):
        self.A = rng.normal(0.0, init_std, (N_HIDDEN, n_in + 1))  # input→hidden
        self.B = np.zeros(n_in + 1)  # (n_in + 1,) input→output
        self.C = np.zeros(N_HIDDEN)  # (5,) hidden→output

    def value(self, x: np.ndarray) -> float:
        """v of one input x (n_in + 1,) whose last entry is the bias 1."""
        return kernels.aen_value(np.asarray(x, dtype=float), self.A, self.B, self.C)


_TRACES = ("z_A", "z_B", "z_C", "z_p", "z_c", "x_prev", "noise", "g_p", "g_c")
"""The learner's own arrays, in the state dict's order (before its extra state)."""

_META = {"": {"version": 1}, "anfis": {"version": 1}, "aen": {"version": 1}}
"""The modules' versions a torch state dict of this learner carries (``_metadata``)."""


def load_arrays(state: Mapping[str, object], names: dict[str, np.ndarray],
                strict: bool) -> None:
    """Copy a state dict's arrays (numpy, or anything ``np.asarray`` reads: torch tensors) into
    ``names`` (state-dict name → the array it fills, in place); missing or unexpected keys are
    an error when ``strict``, a shape that differs always is."""
    if strict:
        missing = sorted(set(names) - set(state))
        extra = sorted(set(state) - set(names) - {"_extra_state"})
        if missing or extra:
            raise KeyError(f"state dict does not fit this learner: missing {missing}, "
                           f"unexpected {extra}")
    for name, target in names.items():
        if name not in state:
            continue
        value = np.asarray(state[name], dtype=float)
        if value.shape != target.shape:
            raise ValueError(f"{name}: saved shape {value.shape}, this learner's {target.shape}")
        target[...] = value


class GaricCompensator:
    """P2 learner: ΔM (2,) N·m, tracking errors e (k,), penalty R → commanded P_dr (2,) N·m.

    Exposes after each :meth:`step`: ``R_hat`` (last TD error, eq. 4), ``v`` (last critic
    output), ``sigma`` (SAM std in use, N·m), ``mu`` (recommended P_dr, N·m).
    :meth:`state_dict` holds weights, traces, counters and the generator state, so a learner
    loaded with :meth:`load_state_dict` continues exactly as the saved one would have.
    """

    has_critic = True
    """R̂, v and σ mean something (the metrics record them; empty for the PI)."""

    def __init__(self, config: GaricConfig | None = None, seed: int = 0):
        cfg = config or GaricConfig()
        self.config = cfg
        self.n_err = len(cfg.error_scale)
        n_x = self.n_err + 2  # errors, R, bias
        self._rng = np.random.default_rng(seed)  # the SAM's noise and the AEN's initial A
        self.anfis = Anfis(cfg.input_scale, cfg.torque_scale, cfg.rule_base)
        self.aen = Aen(self.n_err + 1, cfg.init_weight_std, self._rng)
        self.traces = {name: np.zeros(shape) for name, shape in (
            ("z_A", (N_HIDDEN, n_x)), ("z_B", (n_x,)), ("z_C", (N_HIDDEN,)),  # critic traces
            ("z_p", (N_OUT, N_MF, N_MF)), ("z_c", (N_IN, N_MF)),  # actor traces
            ("x_prev", (n_x,)), ("noise", (N_OUT,)),  # last tick's input and SAM sample
            ("g_p", (N_MF, N_MF)), ("g_c", (N_OUT, N_IN, N_MF)),  # interval ∂μ accumulators
        )}
        self._bind_views()
        self.reset_episode()

    # ---------------------------------------------------------------- state

    def _bind_views(self) -> None:
        """The arrays the steps work on, gathered (the same memory, no copies)."""
        v = _Views()
        v.c, v.p = self.anfis.centres, self.anfis.consequents
        v.A, v.B, v.C = self.aen.A, self.aen.B, self.aen.C
        for name in _TRACES:
            setattr(v, name, self.traces[name])
        v.s_in = self.anfis.input_scale
        v.s_out = self.anfis.torque_scale
        v.err_scale = np.asarray(self.config.error_scale, dtype=float)
        self._w = v

    def _arrays(self) -> dict[str, np.ndarray]:
        """State-dict name → the learner's array (its memory), traces first as torch orders."""
        out = dict(self.traces)
        out.update({f"anfis.{k}": a for k, a in self.anfis.arrays().items()})
        out.update({"aen.A": self.aen.A, "aen.B": self.aen.B, "aen.C": self.aen.C})
        return out

    def state_dict(self) -> OrderedDict:
        """Copies of the arrays and the extra state, named and ordered as torch's
        ``state_dict`` of the module this learner once was (``_metadata`` included)."""
        arrays = self._arrays()
        out: OrderedDict = OrderedDict((k, arrays[k].copy()) for k in _TRACES)
        out["_extra_state"] = self.get_extra_state()
        out.update((k, a.copy()) for k, a in arrays.items() if k not in _TRACES)
        out._metadata = OrderedDict(_META)  # type: ignore[attr-defined]
        return out

    def load_state_dict(self, state: Mapping[str, object], strict: bool = True) -> None:
        """Continue from a saved :meth:`state_dict` (numpy arrays or torch tensors)."""
        if "_extra_state" in state:
            self.set_extra_state(state["_extra_state"])  # type: ignore[arg-type]
        arrays = self._arrays()  # the scales as 0-d copies: read back below
        load_arrays(state, arrays, strict)
        self.anfis.input_scale = float(arrays["anfis.input_scale"])
        self.anfis.torque_scale = float(arrays["anfis.torque_scale"])
        self._bind_views()

    def reset_episode(self) -> None:
        """Start a new episode: clear traces and the pending tick; weights (learning) persist."""
        w = self._w
        for z in (w.z_A, w.z_B, w.z_C, w.z_p, w.z_c, w.g_p, w.g_c, w.noise):
            z.fill(0.0)
        self._r = _Run()

    @property
    def R_hat(self) -> float:
        """Last internal reinforcement R̂ (eq. 4); positive = worse than expected."""
        return self._r.R_hat

    @property
    def v(self) -> float:
        """Last AEN output v: estimated discounted future penalty."""
        return self._r.v

    @property
    def sigma(self) -> float:
        """SAM standard deviation in use (eq. 8), N·m."""
        return self._r.sigma

    def critic_signals(self) -> tuple[float, float, float]:
        """(R̂, v, σ) of the last step, in floats (the metrics row's, every step: one call
        for the three properties)."""
        r = self._r
        return (float(r.R_hat), float(r.v), float(r.sigma))

    @property
    def mu(self) -> np.ndarray:
        """(2,) last recommended P_dr of the ASN, N·m."""
        return np.array(self._r.mu)

    def get_extra_state(self) -> dict:
        r = self._r
        plain = {k: getattr(r, k) for k in _Run.__slots__}  # python scalars: weights_only loads
        plain["mu"] = [float(m) for m in r.mu]
        for k in ("R_acc", "R_hat", "v", "sigma"):
            plain[k] = float(plain[k])
        return {**plain,
                "rng": self._rng.bit_generator.state, "config": asdict(self.config)}

    def set_extra_state(self, state: dict) -> None:
        if list(state["config"]["error_scale"]) != list(self.config.error_scale):
            raise ValueError("saved GARIC learner has a different error_scale (critic inputs)")
        r = _Run()
        for k in _Run.__slots__:
            setattr(r, k, state[k])
        r.mu = (float(r.mu[0]), float(r.mu[1]))
        self._r = r
        self._rng.bit_generator.state = state["rng"]

    # ---------------------------------------------------------------- learning

    def _inputs(self, e: np.ndarray, R_bar: float) -> np.ndarray:
        """AEN input x (k + 2,) = (clip(e/error_scale, ±input_clip), R̄, bias 1), compiled."""
        return kernels.aen_inputs(e, self._w.err_scale, self.config.input_clip, float(R_bar))

    def _learn(self, R_bar: float, x: np.ndarray | None, v_terminal: float | None) -> None:
        """TD update of the interval that ends now (eq. 4–7) for critic and actor, compiled
        (:func:`~.kernels.td_update`; its numpy form is ``tests/reference_kernels.garic_learn``).

        Next state x (its value bootstraps the target), or ``x=None`` with the terminal value
        ``v_terminal`` (a fall ends the TD chain)."""
        cfg, w, r = self.config, self._w, self._r
        p_lim = cfg.p_max / w.s_out if math.isfinite(cfg.p_max) else math.inf
        net = kernels.Net(w.A, w.B, w.C, w.z_A, w.z_B, w.z_C, w.z_p, w.z_c, w.g_p, w.g_c,
                          w.noise, w.p, w.c)
        rates = kernels.Rates(cfg.gamma, cfg.lam, cfg.td_clip, cfg.lr_critic, cfg.lr_actor,
                              cfg.lr_antecedent, p_lim, MIN_GAP)
        r.R_hat, r.v = kernels.td_update(
            w.x_prev, w.x_prev if x is None else x, x is not None, float(v_terminal or 0.0),
            float(R_bar), net, bool(r.explored), int(r.n_g), rates)

    def _tick(self, e: np.ndarray, learn: bool) -> None:
        cfg, w, r = self.config, self._w, self._r
        R_bar = r.R_acc / r.since if r.since else 0.0
        x = self._inputs(e, R_bar)  # (k + 2,) errors, R, bias
        if r.has_prev and learn:
            self._learn(R_bar, x, None)
        elif r.has_prev:
            A, B, C = w.A, w.B, w.C
            r.v = kernels.aen_value(x, A, B, C)
            r.R_hat = R_bar + cfg.gamma * r.v - kernels.aen_value(w.x_prev, A, B, C)  # eq. 4
        else:
            r.v = kernels.aen_value(x, w.A, w.B, w.C)
        w.x_prev[:] = x
        r.has_prev = True
        # SAM, eq. 8: σ from the newest R̂; one unit-variance sample held for the interval
        r.sigma = sam_sigma(r.R_hat, cfg.sigma_scale) if learn else 0.0
        r.explored = r.sigma > SIGMA_EPS * cfg.sigma_scale
        w.noise[:] = self._rng.standard_normal(N_OUT) if r.explored else 0.0
        w.g_p.fill(0.0)
        w.g_c.fill(0.0)
        r.n_g = 0
        r.R_acc = 0.0
        r.since = 0

    def end_episode(self, e: np.ndarray, fell: bool, learn: bool = True) -> None:
        """Close the episode's last, partial interval (call after the last :meth:`step`).

        Without it the steps after the last tick would never be learnt from (with ticks as long
        as an episode, nothing would be). ``fell=False``: the episode was cut by its time limit,
        so the target bootstraps on v(x_end) (the task goes on); ``fell=True``: a fall is
        terminal, target R̄ + γ·fall_penalty/(1 − γ) (the fall guard that ends the TD chain).
        """
        r = self._r
        if not (learn and r.has_prev and r.since):
            return
        cfg = self.config
        R_bar = r.R_acc / r.since
        if fell:
            self._learn(R_bar, None, cfg.fall_penalty / (1.0 - cfg.gamma) if cfg.gamma < 1
                        else cfg.fall_penalty)
        else:
            self._learn(R_bar, self._inputs(np.asarray(e, dtype=float), R_bar), None)
        r.since = 0
        r.R_acc = 0.0
        r.explored = False

    def step(self, dM: np.ndarray, e: np.ndarray, R: float, learn: bool = True) -> np.ndarray:
        """One control step: ΔM (2,) N·m, tracking errors e (k,), penalty R ∈ {0, 1} → P_dr (2,).

        R is the external reinforcement observed now (1 when |ZMP error| > limit, else 0).
        ``learn=False``: no weight or trace change and no exploration (σ = 0, P_dr = μ); R̂ and v
        are still evaluated for logging.
        """
        r, w = self._r, self._w
        r.R_acc += float(R)
        r.since += 1
        if not r.has_prev or r.since >= self.config.update_every:
            self._tick(np.asarray(e, dtype=float), learn)
        acc = bool(learn and r.explored)  # the SAM explores: accumulate ∂μ for the actor
        d0, d1 = dM.tolist()  # (Python floats, the same doubles: cheaper arithmetic below)
        y0, y1 = self._act(d0 / w.s_in, d1 / w.s_in, acc)
        if acc:
            r.n_g += 1
        s = w.s_out
        r.mu = (s * y0, s * y1)
        lim = self.config.p_max
        if r.explored:
            n0, n1 = w.noise.tolist()
            P = (r.mu[0] + r.sigma * n0, r.mu[1] + r.sigma * n1)
        else:
            P = r.mu
        return np.array((min(max(P[0], -lim), lim), min(max(P[1], -lim), lim)))

    def _act(self, ux: float, uy: float, accumulate: bool) -> tuple[float, float]:
        """Normalised ASN output for the scaled ΔM, accumulating ∂μ while exploring: compiled
        (:func:`~.kernels.act`; its numpy form is ``tests/reference_kernels.garic_act``)."""
        w = self._w
        return kernels.act(ux, uy, w.c, w.p, w.g_p, w.g_c, accumulate)

    def recommended(self, dM: np.ndarray) -> np.ndarray:
        """The ASN's recommended P_dr (2,) N·m for ΔM (2,) N·m, without side effects."""
        return self.anfis.predict_np(np.asarray(dM, dtype=float))


class _Views:
    """The learner's arrays and scales gathered for the step (plain attributes: fast)."""

    c: np.ndarray  # (2, 5) MF centres
    p: np.ndarray  # (2, 5, 5) consequents
    A: np.ndarray  # (5, k + 2) input→hidden
    B: np.ndarray  # (k + 2,) input→output
    C: np.ndarray  # (5,) hidden→output
    z_A: np.ndarray
    z_B: np.ndarray
    z_C: np.ndarray
    z_p: np.ndarray
    z_c: np.ndarray
    x_prev: np.ndarray
    noise: np.ndarray
    g_p: np.ndarray
    g_c: np.ndarray
    s_in: float
    s_out: float
    err_scale: np.ndarray


class _Run:
    """Per-episode scalars of the learner (saved in the state_dict's extra state)."""

    __slots__ = ("has_prev", "since", "R_acc", "n_g", "R_hat", "v", "sigma", "explored", "mu")

    def __init__(self) -> None:
        self.has_prev = False  # a previous tick exists in this episode
        self.since = 0  # control steps since the last tick
        self.R_acc = 0.0  # Σ R over the current interval
        self.n_g = 0  # steps accumulated into g_p, g_c
        self.R_hat = 0.0
        self.v = 0.0
        self.sigma = 0.0
        self.explored = False  # the SAM sample of this interval is non-zero
        self.mu = (0.0, 0.0)


