"""``bipedrl bench``: where the time of one control step goes.

Cases, each on the same robot and the same posture:

* ``bare_step``: a plain PyBullet user's cost — ``stepSimulation`` of the robot on
  PyBullet's rigid contact with constant torques, nothing else.
* ``loop/<contact>/<controller>``: the real experiment loop
  (:func:`bipedrl.experiment.run`, writer in its child process), µs per step from the
  loop's own clock, and a breakdown measured by an instrumented copy of the loop (see
  :func:`_breakdown`: sense, pad, model, P1, P2_P3, record, apply, physics), and the rest of
  the real loop (support detection, fall checks, batches to the recorder, Python overhead)
  as ``other_us``. (The stand-in PD updates the model inside P1.)

Each case is run ``REPEATS`` times, each run next to a bare-step measurement; a figure is
the minimum over its repeats, and ``ratio_to_bare`` divides a loop by the bare step measured
beside it (``bare_us``). Prints a markdown table, saves ``bench.csv`` and ``bench.md``, and
ends with the line ``loop/bare_step ratio: X.XX`` for :data:`RATIO_CASE`, the full loop of
footpad, sensing, model, computed torque P1 and recording.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import pandas as pd

from bipedrl.config import Config, ContactConfig


def _bare_step(seconds: float) -> float:
    from bipedrl.experiment import build

    with tempfile.TemporaryDirectory() as tmp:
        cfg = Config(name="bench", contact=ContactConfig(kind="rigid")).validate()
        b = build(cfg, Path(tmp))
        pb, plant = b.plant.pb, b.plant
        plant.reset(b.init, sink=b.sink)
        tau = b.controller.torques(plant.sense(), b.reference.at(0))
        pb.setJointMotorControlArray(plant.robot, plant.joint_ids, pb.TORQUE_CONTROL,
                                     forces=tau.tolist(), physicsClientId=plant.cid)
        n = int(seconds / cfg.dt)
        t0 = time.perf_counter()
        for _ in range(n):
            pb.setJointMotorControlArray(plant.robot, plant.joint_ids, pb.TORQUE_CONTROL,
                                         forces=tau.tolist(), physicsClientId=plant.cid)
            pb.stepSimulation(physicsClientId=plant.cid)
        dt = (time.perf_counter() - t0) / n
        plant.close()
    return dt * 1e6


PARTS = ("sense", "pad", "model", "P1", "P2_P3", "record", "apply", "physics")
"""The parts of a control step the breakdown times (µs each, ``<part>_us`` columns)."""


def _breakdown(cfg: Config, seconds: float) -> dict[str, float]:
    """µs per step of each part, from an instrumented copy of the loop: ``sense`` (PyBullet
    reads, corner kinematics, the State), ``pad`` (the footpad law), ``model`` (Pinocchio
    update), ``P1``, ``P2_P3`` (compensator and impact controller), ``record`` (torque
    saturation and the metrics row), ``apply`` (torques and pad forces into PyBullet),
    ``physics`` (``stepSimulation``). The real loop's remainder (support detection, fall
    checks, batches to the recorder) is ``other_us`` in the table."""
    import numpy as np

    from bipedrl.balance.support import SupportDetector
    from bipedrl.experiment import _record_step, _torque_limits, build
    from bipedrl.recording.columns import N_METRICS, PHASES, SUPPORTS
    from bipedrl.robot.joints import paper_to_urdf

    pc = time.perf_counter
    parts = dict.fromkeys(PARTS, 0.0)
    with tempfile.TemporaryDirectory() as tmp:
        b = build(cfg, Path(tmp))
        plant, ctrl = b.plant, b.controller
        plant.reset(b.init, pivot=b.pivot, sink=b.sink, tilt=b.tilt)  # type: ignore[attr-defined]
        pb = plant.pb
        if plant.pad is not None:  # time the pad law inside sense()
            pad_forces = plant.pad.forces

            def timed_pad(*a):
                t = pc()
                out = pad_forces(*a)
                parts["pad"] += pc() - t
                return out

            plant.pad.forces = timed_pad  # type: ignore[method-assign]
        model = getattr(ctrl.P1, "model", None)
        split = model is not None and hasattr(ctrl.P1, "update_model")  # computed torque
        if split:
            ctrl.P1.update_model = False  # type: ignore[attr-defined]
        n = int(round((cfg.duration or b.reference.duration) / cfg.dt))
        row = np.zeros(N_METRICS)
        lim, perm = _torque_limits(cfg), paper_to_urdf("left")
        support = SupportDetector()
        for k in range(n):
            t0 = pc()
            s = plant.sense()
            s.support = support.update(s.foot_normal_force())
            ref = b.reference.at(k)
            t1 = pc()
            if split:
                model.update(s)  # type: ignore[union-attr]
            t2 = pc()
            tau = ctrl.P1.torques(s, ref)
            t3 = pc()
            for term in (ctrl.P2, ctrl.P3):
                if term is not None:
                    tau = tau + term.torques(s, ref)
            t4 = pc()
            tau_sat, _ = _record_step(row, s.t, 0, PHASES.index(b.reference.phase_at(k)),
                                      SUPPORTS.index(s.support), s.base_pos, s.base_quat,
                                      s.sole_forces, ctrl.signals(), tau, lim, s.q, s.dq, ref.q0,
                                      ref.dq0, perm, ref.zmp0, s.corner_points)
            t5 = pc()
            plant.apply(tau_sat)
            pb.setJointMotorControlArray(plant.robot, plant.joint_ids, pb.TORQUE_CONTROL,
                                         forces=plant._tau.tolist(), physicsClientId=plant.cid)
            if plant.pad is not None:
                plant.apply_pad_forces(plant._points, plant._corner_f, plant._normal_f)
            t6 = pc()
            pb.stepSimulation(physicsClientId=plant.cid)
            if plant.pad is None:
                plant._read_rigid_contacts()
            plant._k += 1
            plant.t = plant._k * plant.dt
            t7 = pc()
            for name, dt in zip(PARTS[2:], (t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5, t7 - t6),
                                strict=True):
                parts[name] += dt
            parts["sense"] += t1 - t0
        plant.close()
    parts["sense"] -= parts["pad"]
    return {k: v / n * 1e6 for k, v in parts.items()}


def _loop(cfg: Config) -> tuple[float, dict]:
    from bipedrl.experiment import run

    with tempfile.TemporaryDirectory() as tmp:
        s = run(cfg, Path(tmp))
    return float(s["loop_us_per_step"]), s


def compose(overrides: list[str]) -> Config:
    """A typed config from conf/ (as ``bipedrl run`` would build it)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from bipedrl.cli import conf_dir
    from bipedrl.config import register, to_typed

    register()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = to_typed(hydra_compose(config_name="config", overrides=overrides))
    GlobalHydra.instance().clear()
    return cfg


CASES = [
    ("loop/rigid/stand_pd", ["experiment=stand", "contact=rigid"]),
    ("loop/footpad/stand_pd", ["experiment=stand"]),
    ("loop/footpad/tracking (flat_halfstep)", ["experiment=flat_halfstep"]),
    ("loop/footpad/tracking_rl (flat_halfstep)", ["experiment=flat_halfstep",
                                                  "controller=tracking_rl"]),
    ("loop/footpad/hybrid (flat_halfstep)", ["experiment=flat_halfstep", "controller=hybrid"]),
    # issue 11: hybrid is P1(q_ref) + P2 + P3; q_ref's IK runs every 5 steps by default
    ("loop/footpad/hybrid, no q_ref (flat_halfstep)", ["experiment=flat_halfstep",
                                                       "controller=hybrid",
                                                       "controller.qref=false"]),
    ("loop/footpad/hybrid, q_ref IK every step (flat_halfstep)",
     ["experiment=flat_halfstep", "controller=hybrid", "controller.balancing.solve_every=1"]),
]
RATIO_CASE = "loop/footpad/tracking (flat_halfstep)"
"""The full loop of the ratio line: footpad, sensing, model, P1 and recording (issue 5's
definition); the compensated mixes after it cost what their terms add."""


def cases() -> list[tuple[str, Config]]:
    return [(name, compose(ov)) for name, ov in CASES]


REPEATS = 5
"""Each figure is the minimum over this many repeats: on a shared virtual machine the noise
(other processes, CPU steal) only ever adds time."""


def bench(seconds: float = 2.0, out_dir: Path | str = "runs/bench") -> pd.DataFrame:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows, bares = [], []
    for name, cfg in cases():
        cfg.duration = seconds if cfg.gait.kind == "stand" else 0.0
        cfg.recording.progress = "off"
        cfg.validate()
        # The bare step is measured next to each loop run, not once at the start: on a
        # shared virtual machine the speed drifts by ±50 % over minutes, and a ratio of two
        # figures taken at different times measures the drift.
        loops, bare_c = [], []
        for _ in range(REPEATS):
            bare_c.append(_bare_step(seconds / 2))
            loops.append(_loop(cfg)[0])
        bares += bare_c
        total, bare = min(loops), min(bare_c)
        runs = [_breakdown(cfg, seconds) for _ in range(REPEATS)]
        parts = {k: min(r[k] for r in runs) for k in runs[0]}
        rows.append({"case": name, "us_per_step": total, "bare_us": bare,
                     "ratio_to_bare": total / bare, "real_time_factor": 1e6 / total / 1000,
                     **{f"{k}_us": v for k, v in parts.items()},
                     "other_us": max(0.0, total - sum(parts.values()))})
    b = min(bares)
    rows.insert(0, {"case": "bare_step (rigid, stepSimulation only)", "us_per_step": b,
                    "bare_us": b, "ratio_to_bare": 1.0, "real_time_factor": 1e6 / b / 1000})
    df = pd.DataFrame(rows)
    df.to_csv(out_dir / "bench.csv", index=False)
    md = _markdown(df)
    (out_dir / "bench.md").write_text(md + "\n")
    print(md)
    full = next(r for r in rows if r["case"] == RATIO_CASE)
    print(f"loop/bare_step ratio: {full['ratio_to_bare']:.2f}")
    return df


def _markdown(df: pd.DataFrame) -> str:
    """A markdown table, numbers to 0.1 (µs) / 0.01 (ratios)."""
    def cell(col: str, x: object) -> str:
        if isinstance(x, float):
            if x != x:  # nan
                return ""
            return f"{x:.2f}" if col in ("ratio_to_bare", "real_time_factor") else f"{x:.1f}"
        return str(x)
    lines = ["| " + " | ".join(df.columns) + " |", "|" + "---|" * len(df.columns)]
    lines += ["| " + " | ".join(cell(c, v) for c, v in zip(df.columns, row, strict=True)) + " |"
              for row in df.itertuples(index=False)]
    return "\n".join(lines)


__all__ = ["bench"]
