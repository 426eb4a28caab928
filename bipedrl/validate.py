"""Range checks of every number in a run's config, before anything is built.

:func:`check_values` walks the config (the typed :class:`~bipedrl.config.Config`, or Hydra's
DictConfig before it becomes one, so that a dataclass's own ``__post_init__`` never sees a
zero time step) and raises :class:`~bipedrl.config.ConfigError` with one line that names the
key, the value and its valid range:

* every float anywhere (lists included) must be finite: NaN and ±inf are refused (+inf only
  where the range says so: a clamp that is off);
* every key of :data:`RANGES` must lie in its range (an open bound ``(`` excludes the value);
* pushes act on a body the robot has, ``dq0_sign`` is ±1, ``compensator.load`` exists;
* a height step (``terrain.height_step.height`` ≠ 0) is under a footstep of the run's gait on
  the biped.

The ranges keep out what cannot be a robot, a time or a gain (negative masses, a zero time
step, a model mass scale of −1, an episode of 10^300 s whose rows would not fit in memory);
they are wide on purpose, so that an experiment at the edge of sense is still allowed. Every
key is checked whether or not the run uses it (a nonsense value is refused even where it would
be ignored). ``duration`` is capped because the loop preallocates an episode's rows.
"""

from __future__ import annotations

import dataclasses
import math
import os
from functools import cache
from typing import Any

from bipedrl.errors import ConfigError

INF = math.inf

RANGES: dict[str, tuple[float, float, str, str]] = {
    # key: (low, high, bounds "[]" "(]" "[)" "()", unit)
    "seed": (0, 2**32 - 1, "[]", ""),
    "duration": (0, 600, "[]", "s (0: the gait's length)"),
    "dt": (1e-4, 0.01, "[]", "s"),
    "episodes": (1, 10_000, "[]", ""),
    "toy.mass": (0, 1000, "(]", "kg"),
    "toy.com_height": (0, 5, "(]", "m"),
    "toy.inertia": (0, 1000, "(]", "kg·m² (each)"),
    "toy.kp": (0, 1e6, "[]", "N·m/rad"),
    "toy.kd": (0, 12, "[]", "N·m·s/rad"),
    "toy.kd_trunk": (0, 1e4, "[]", "N·m·s/rad"),
    "toy.p_dr_filter": (0, 10, "[]", "s"),
    "robot.model_mass_scale": (0, 10, "(]", "(factor)"),
    "robot.model_inertia_scale": (0, 10, "(]", "(factor)"),
    "robot.torque_limit_leg": (0, 1e4, "(]", "N·m"),
    "robot.torque_limit_upper": (0, 1e4, "(]", "N·m"),
    "contact.k": (0, 1e6, "(]", "N/m"),
    "contact.lam": (0, 1e7, "[]", "N·s/m²"),
    "contact.c0": (0, 1e5, "[]", "N·s/m"),
    "contact.k_m": (0, 1e6, "(]", "N/m"),
    "contact.tau_m": (0, 10, "(]", "s"),
    "contact.thickness": (0, 0.1, "(]", "m"),
    "contact.k_t": (0, 1e6, "(]", "N/m"),
    "contact.d_t": (0, 1e5, "[]", "N·s/m"),
    "contact.mu": (0, 10, "(]", ""),
    "contact.sensor_noise": (0, 1000, "[]", "N"),
    "contact.sensor_bias": (-1000, 1000, "[]", "N"),
    "robot.model_error.trunk.mass": (0, 10, "(]", "(factor)"),
    "robot.model_error.trunk.inertia": (0, 10, "(]", "(factor)"),
    "robot.model_error.legs.mass": (0, 10, "(]", "(factor)"),
    "robot.model_error.legs.inertia": (0, 10, "(]", "(factor)"),
    "robot.model_error.arms.mass": (0, 10, "(]", "(factor)"),
    "robot.model_error.arms.inertia": (0, 10, "(]", "(factor)"),
    "disturbance.test_push.impulse": (0, 1e3, "[]", "N·s"),
    "disturbance.test_push.phase": (0, 1, "[]", "(fraction of the step)"),
    "disturbance.test_push.step": (0, 100, "[]", ""),
    "disturbance.test_push.duration": (0, 1, "(]", "s"),
    "disturbance.impulses.step": (0, 100, "[]", ""),
    "disturbance.impulses.phase": (0, 1, "[]", "(fraction of the step)"),
    "disturbance.impulses.impulse": (-1e3, 1e3, "[]", "N·s (each)"),
    "disturbance.impulses.duration": (0, 1, "(]", "s"),
    "disturbance.impulses.point": (-2, 2, "[]", "m (each)"),
    "terrain.slope_x_deg": (-20, 20, "[]", "deg"),
    "terrain.slope_y_deg": (-20, 20, "[]", "deg"),
    "terrain.height_step.step": (1, 100, "[]", "(footstep of the gait, 1-based)"),
    "terrain.height_step.height": (-0.1, 0.1, "[]", "m (0: off)"),
    "gait.knee_bend": (0, 1.5, "[]", "rad"),
    "gait.step_length": (0, 1.0, "(]", "m"),
    "gait.step_period": (0.2, 5, "[]", "s"),
    "gait.ds_fraction": (0, 1, "()", ""),
    "gait.n_steps": (2, 100, "[]", ""),
    "gait.com_height": (0.5, 1.5, "[]", "m"),
    "gait.foot_spacing": (0, 0.6, "(]", "m"),
    "gait.zmp_offset_x": (-0.08, 0.17, "[]", "m (inside the sole)"),
    "gait.clearance": (0, 0.3, "(]", "m"),
    "gait.landing_velocity": (0, 2, "[]", "m/s"),
    "gait.preview_horizon": (0, 10, "(]", "s"),
    "gait.preview_dt": (0, 0.1, "(]", "s"),
    "gait.q_weight": (0, 1e9, "(]", "1/m²"),
    "gait.r_weight": (0, 1e3, "(]", "s⁶/m²"),
    "gait.refine_iterations": (0, 50, "[]", ""),
    "gait.arm_swing_amplitude": (0, 1.5, "[]", "rad"),
    "gait.elbow_angle": (-2.5, 0.5, "[]", "rad"),
    "gait.halfstep_ds_tail": (0, 5, "[]", "s"),
    "gait.t_stand": (0, 60, "[]", "s"),
    "gait.t_start": (0, 10, "(]", "s"),
    "gait.t_stop": (0, 10, "(]", "s"),
    "gait.t_settle": (0, 60, "[]", "s"),
    "gait.dt": (0, 0.01, "(]", "s"),
    "controller.observer_tau": (0, 10, "[]", "s"),
    "controller.kp_leg": (0, 1e5, "[]", "N·m/rad"),
    "controller.kd_leg": (0, 1e3, "[]", "N·m·s/rad"),
    "controller.kd_ankle": (0, 12, "[]", "N·m·s/rad (2·I/dt of the foot at 1 ms)"),
    "controller.kp_upper": (0, 1e5, "[]", "N·m/rad"),
    "controller.kd_upper": (0, 1e3, "[]", "N·m·s/rad"),
    "controller.gains.legs.omega_n": (0, 200, "(]", "rad/s"),
    "controller.gains.legs.zeta": (0, 10, "(]", ""),
    "controller.gains.waist.omega_n": (0, 200, "(]", "rad/s"),
    "controller.gains.waist.zeta": (0, 10, "(]", ""),
    "controller.gains.arms.omega_n": (0, 200, "(]", "rad/s"),
    "controller.gains.arms.zeta": (0, 10, "(]", ""),
    "controller.gains.swing_omega_n": (0, 200, "[]", "rad/s (0 = the legs' poles)"),
    "controller.gains.swing_force": (0, 1e4, "[]", "N"),
    "controller.compensator.garic.gamma": (0, 1, "[]", ""),
    "controller.compensator.garic.lam": (0, 1, "[]", ""),
    "controller.compensator.garic.lr_critic": (0, 10, "[]", ""),
    "controller.compensator.garic.lr_actor": (0, 10, "[]", ""),
    "controller.compensator.garic.lr_antecedent": (0, 10, "[]", ""),
    "controller.compensator.garic.sigma_scale": (0, 1000, "(]", "N·m"),
    "controller.compensator.garic.input_scale": (0, 1e4, "(]", "N·m"),
    "controller.compensator.garic.torque_scale": (0, 1000, "(]", "N·m"),
    "controller.compensator.garic.update_every": (1, 100_000, "[]", "steps"),
    "controller.compensator.garic.error_scale": (0, 100, "(]", "(each)"),
    "controller.compensator.garic.init_weight_std": (0, 100, "[]", ""),
    "controller.compensator.garic.input_clip": (0, 1e3, "(]", ""),
    "controller.compensator.garic.p_max": (0, 1e4, "(]", "N·m, or inf: no clamp"),
    "controller.compensator.garic.td_clip": (0, 1e3, "(]", ", or inf: no clip"),
    "controller.compensator.garic.fall_penalty": (0, 1e3, "[]", ""),
    "controller.compensator.pi.kp": (0, 100, "[]", ""),
    "controller.compensator.pi.ki": (0, 1e4, "[]", "1/s"),
    "controller.compensator.pi.p_max": (0, 1000, "(]", "N·m"),
    "controller.p3.omega_n": (0, 100, "(]", "rad/s"),
    "controller.p3.zeta": (0, 10, "(]", ""),
    "controller.p3.window": (0, 1, "(]", "s"),
    "controller.p3.f_max": (0, 1e4, "[]", "N"),
    "controller.p3.m_max": (0, 1e3, "[]", "N·m"),
    "controller.p3.fade": (0, 1, "[]", ""),
    "disturbance.dq0_paper": (-math.pi, math.pi, "[]", "rad (each)"),
    "disturbance.payload_kg": (0, 200, "[]", "kg"),
    "disturbance.pushes.force": (-1e5, 1e5, "[]", "N (each)"),
    "disturbance.pushes.point": (-2, 2, "[]", "m (each)"),
    "disturbance.pushes.start": (0, 600, "[]", "s"),
    "disturbance.pushes.duration": (0, 600, "[]", "s"),
    "fall.max_tilt_deg": (0, 180, "(]", "deg"),
    "fall.min_pelvis_height": (0, 2, "[]", "m"),
    "balance.z1_margin": (0, 0.1, "[]", "m"),
    "balance.zmp_error_limit": (0, 1, "(]", "m"),
    "recording.tf_period": (0, 1, "(]", "s"),
}
"""Valid range of each numeric key (for a list: of each item; ``disturbance.pushes.*``: of
that field of every push)."""
PREFIX_RANGES: dict[str, tuple[float, float, str, str]] = {
    "controller.stabilizer.": (0, 1e6, "[]", "(gains, times, forces: ≥ 0)"),
}
"""The range of a key under these prefixes that has none of its own in RANGES (the q_ref
generator's and the double-support PI's many settings, each documented in its dataclass)."""
RANGES.update({
    "controller.stabilizer.com_height": (0.5, 1.5, "[]", "m"),
    "controller.stabilizer.ankle_max": (0, 0.5, "[]", "rad"),
    "controller.stabilizer.cop_margin": (0, 0.05, "[]", "m"),
    "controller.stabilizer.debounce": (1, 1000, "[]", "steps"),
})
RANGES.update({  # the residual on q_ref, bipedrl train and its env (issue 28)
    "controller.residual.period": (1, 10_000, "[]", "control steps"),
    "controller.residual.pd_max": (0, 0.2, "[]", "m"),
    "controller.residual.ankle_max": (0, 0.2, "[]", "rad"),
    "controller.residual.tau": (0, 10, "[]", "s"),
    "algo.learning_rate": (0, 1, "(]", ""),
    "algo.gamma": (0, 1, "[]", ""),
    "algo.net_arch": (1, 4096, "[]", "units (each)"),
    "algo.n_steps": (1, 10**7, "[]", "env steps"),
    "algo.batch_size": (1, 10**6, "[]", ""),
    "algo.n_epochs": (1, 1000, "[]", ""),
    "algo.gae_lambda": (0, 1, "[]", ""),
    "algo.clip_range": (0, 10, "(]", ""),
    "algo.ent_coef": (0, 10, "[]", ""),
    "algo.log_std_init": (-20, 5, "[]", ""),
    "algo.buffer_size": (1, 10**8, "[]", "transitions"),
    "algo.learning_starts": (0, 10**8, "[]", "env steps"),
    "train.total_steps": (1, 10**9, "[]", "env steps"),
    "train.eval_every": (1, 10**9, "[]", "env steps"),
    "train.eval_episodes": (1, 10_000, "[]", ""),
    "train.eval_seed": (0, 2**32 - 1, "[]", ""),
    "train.checkpoint_every": (0, 10**9, "[]", "env steps (0: none)"),
    "env.conditions.slope_x_deg": (-30, 30, "[]", "deg (each)"),
    "env.conditions.slope_y_deg": (-30, 30, "[]", "deg (each)"),
    "env.conditions.push_impulse": (0, 1000, "[]", "N·s (each)"),
    "env.conditions.push_steps": (0, 1000, "[]", "gait steps (each)"),
    "env.conditions.push_phase": (0, 1, "[]", "of the single support (each)"),
    "env.conditions.model_mass_scale": (0, 10, "(]", "(factor, each)"),
    "env.conditions.sensor_noise": (0, 1000, "[]", "N (each)"),
    "env.reward.alive": (-1000, 1000, "[]", ""),
    "env.reward.w_zmp": (0, 1000, "[]", ""),
    "env.reward.zmp_scale": (0, 1, "(]", "m"),
    "env.reward.zmp_clip": (0, 10**6, "(]", ""),
    "env.reward.w_action": (0, 1000, "[]", ""),
    "env.reward.fall_penalty": (0, 10**6, "[]", ""),
})
INF_OK = {"controller.compensator.garic.p_max", "controller.compensator.garic.td_clip"}
"""Keys where +inf means "no limit" (and is their default)."""

CHOICES: dict[str, tuple[str, ...]] = {
    "robot.name": ("table1",),
    "toy.start": ("balance", "upright"),
}
"""String keys with a fixed set of values that no component checks at start-up."""


def _config_error(msg: str) -> Exception:
    return ConfigError(msg)


def _get(node: Any, key: str) -> Any:
    if isinstance(node, dict):
        return node.get(key)
    if hasattr(node, "keys") and not dataclasses.is_dataclass(node):  # a DictConfig
        return node.get(key)
    return getattr(node, key, None)


def _lookup(cfg: Any, path: str) -> Any:
    node = cfg
    for part in path.split("."):
        if node is None:
            return None
        node = _get(node, part)
    return node


def _items(node: Any) -> list[tuple[str, Any]]:
    """(name, value) of a dataclass, dict or DictConfig node."""
    if dataclasses.is_dataclass(node) and not isinstance(node, type):
        return [(f.name, getattr(node, f.name)) for f in dataclasses.fields(node)]
    if hasattr(node, "items"):
        return list(node.items())
    return []


def _is_list(x: Any) -> bool:
    return isinstance(x, (list, tuple)) or type(x).__name__ == "ListConfig"


def _walk(node: Any, prefix: str = ""):
    """(dotted key, value) of every leaf; list items as ``key[i]``."""
    for name, value in _items(node):
        key = f"{prefix}{name}"
        if _is_list(value):
            for i, v in enumerate(value):
                if _items(v):
                    yield from _walk(v, f"{key}[{i}].")
                else:
                    yield f"{key}[{i}]", v
        elif _items(value):
            yield from _walk(value, f"{key}.")
        else:
            yield key, value


def _num(x: float) -> str:
    return str(x) if isinstance(x, int) else f"{x:g}"


def _range_text(lo: float, hi: float, bounds: str, unit: str) -> str:
    return f"{bounds[0]}{_num(lo)}, {_num(hi)}{bounds[1]}{(' ' + unit) if unit else ''}"


def _schema_key(key: str) -> str:
    """``disturbance.pushes[0].start`` -> ``disturbance.pushes.start``; ``toy.inertia[2]`` ->
    ``toy.inertia``."""
    import re

    return re.sub(r"\[\d+\]", "", key)


@cache
def link_names() -> tuple[str, ...]:
    """The bodies of the robot a push can act on (the plant's URDF links)."""
    import re

    from bipedrl.robot.params import RobotParams
    from bipedrl.robot.urdf import urdf_string

    return tuple(re.findall(r'<link name="([^"]+)"', urdf_string(RobotParams())))


def check_values(cfg: Any) -> None:
    """Raise ConfigError (one line: key, value, valid range) for a value out of range."""
    if type(cfg).__name__ == "DictConfig":  # plain dicts are walked ten times faster
        from omegaconf import OmegaConf

        cfg = OmegaConf.to_container(cfg, resolve=False)
    for key, value in _walk(cfg):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        sk = _schema_key(key)
        spec = RANGES.get(sk) or next((r for p, r in PREFIX_RANGES.items()
                                       if sk.startswith(p)), None)
        inf_ok = sk in INF_OK and value == INF  # a clamp that is off
        if inf_ok:
            continue
        if isinstance(value, float) and not math.isfinite(value) and not inf_ok:
            valid = f"; valid range {_range_text(*spec)}" if spec else ""
            raise _config_error(f"{key}={value}: must be a finite number{valid}")
        if spec is None:
            continue
        lo, hi, bounds, _ = spec
        ok_lo = value > lo if bounds[0] == "(" else value >= lo
        ok_hi = value < hi if bounds[1] == ")" else value <= hi
        if not (ok_lo and ok_hi):
            raise _config_error(f"{key}={_num(value)}: out of range; valid range "
                                f"{_range_text(*spec)}")
    _check_pushes(cfg)
    _check_height_step(cfg)
    for key, options in CHOICES.items():
        v = _lookup(cfg, key)
        if v is not None and v not in options:
            raise _config_error(f"{key}={v!r} is not valid; choose one of: "
                                f"{', '.join(options)}")
    name = _get(cfg, "name")
    if isinstance(name, str) and (not name or "/" in name or name in (".", "..")):
        raise _config_error(f"name={name!r}: must be a non-empty word without '/' (it names "
                            "the run folder)")
    sign = _lookup(cfg, "disturbance.dq0_sign")
    if sign is not None and sign not in (-1, 1):
        raise _config_error(f"disturbance.dq0_sign={sign}: must be -1 or 1")
    dq0 = _lookup(cfg, "disturbance.dq0_paper")
    if dq0 is not None and len(dq0) > 18:
        raise _config_error(f"disturbance.dq0_paper: {len(dq0)} values; at most 18 (joints "
                            "1..18 of the paper)")
    comp = _lookup(cfg, "controller.compensator")
    load = _get(comp, "load") if comp is not None else None
    if load and _get(comp, "kind") != "none" and not os.path.isfile(str(load)):
        raise _config_error(f"controller.compensator.load={load}: no such file (a policy.pt "
                            "of an earlier run)")


def _check_height_step(cfg: Any) -> None:
    """A height step needs the biped and a gait with footsteps, and its step must be one."""
    from bipedrl.gait.config import footstep_count

    hs = _lookup(cfg, "terrain.height_step")
    height, step = _get(hs, "height"), _get(hs, "step")
    if not height or not isinstance(step, int) or isinstance(height, str):
        return  # off (or an interpolation the typed pass checks)
    plant = _lookup(cfg, "plant")
    if plant not in (None, "biped"):
        raise _config_error(f"terrain.height_step.height={_num(height)}: a height step needs "
                            f"plant=biped, not plant={plant}")
    kind, n = _lookup(cfg, "gait.kind"), _lookup(cfg, "gait.n_steps")
    if not isinstance(kind, str) or not isinstance(n, int):
        return
    count = footstep_count(kind, n)
    if count == 0:
        raise _config_error(f"terrain.height_step.height={_num(height)}: gait={kind} has no "
                            "footsteps; use a walk or the half-step (or height=0: off)")
    if not 1 <= step <= count:
        raise _config_error(f"terrain.height_step.step={step}: not a footstep of this gait; "
                            f"valid 1..{count} (gait.kind={kind})")


def _check_pushes(cfg: Any) -> None:
    names = link_names()
    for key, vecs in (("pushes", ("force", "point")), ("impulses", ("impulse", "point"))):
        for i, p in enumerate(_lookup(cfg, f"disturbance.{key}") or []):
            link = _get(p, "link")
            if link not in names:
                raise _config_error(f"disturbance.{key}[{i}].link={link}: no such body; choose "
                                    f"one of: {', '.join(names)}")
            _check_vectors(key, i, p, vecs)


def _check_vectors(key: str, i: int, p: Any, vecs: tuple[str, ...]) -> None:
    for vec in vecs:
        v = _get(p, vec)
        if v is not None and len(v) != 3:
            raise _config_error(f"disturbance.{key}[{i}].{vec}: {len(v)} values; must be 3 "
                                "(x, y, z)")
