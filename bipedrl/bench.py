"""``bipedrl bench``: where the time of one control step goes.

Cases, each on the same robot and the same posture:

* ``bare_step``: a plain engine user's cost — ``stepSimulation`` (PyBullet) or ``mj_step``
  (MuJoCo) of the robot on the engine's rigid contact with constant torques, nothing else.
* ``loop/<contact>/<controller>``: the real experiment loop
  (:func:`bipedrl.experiment.run.run`, writer in its child process), µs per step from the
  loop's own clock, and a breakdown measured by the loop's timing hook (see
  :func:`_breakdown`: the same loop with its timing hook — sense, pad, model, qref, P1, P2_P3,
  residual, record, apply, physics), and the rest of the real loop (support detection, the
  nominal reference, P2's and P3's hand-over to q_ref, fall checks, batches to the recorder,
  Python overhead) as ``other_us``. (The stand-in PD updates the model inside P1.)

Each case is run ``REPEATS`` times, each run next to a bare-step measurement; a figure is
the minimum over its repeats, and ``ratio_to_bare`` divides a loop by the bare step measured
beside it (``bare_us``). Prints a markdown table, saves ``bench.csv`` and ``bench.md``, and
ends with the line ``loop/bare_step ratio: X.XX`` for :data:`RATIO_CASE`, the full loop of
footpad, sensing, model, computed torque P1 and recording (PyBullet).

Engines (issue 29): every case runs on PyBullet; the cases of :data:`ENGINE_CASES` run on
MuJoCo too (``sim=mujoco``, when it is installed), each row naming its ``engine``, and the
last line gives the MuJoCo speed-up of :data:`SPEEDUP_CASE` (PyBullet µs / MuJoCo µs),
measured apart from the table: the two engines' loops alternate, :data:`REPEATS` pairs, each
engine's minimum (:func:`_paired`). The table's rows of the two engines are minutes apart, and
on a shared machine whose speed drifts over minutes their ratio measured the drift (issue 29:
the same code gave 1.14× from the rows on a quiet machine, 2.01× and 2.85× under load, where
loops alternating in the same minutes gave 1.52× by the wall clock, 1.57× by CPU time).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import pandas as pd

from bipedrl.config import Config, compose
from bipedrl.sim.base import SimConfig
from bipedrl.sim.footpad import ContactConfig


def _bare_step(seconds: float, engine: str = "pybullet") -> float:
    """µs per engine step (``stepSimulation`` / ``mj_step``) of the robot on rigid contact
    with constant torques."""
    from bipedrl.experiment.build import build

    with tempfile.TemporaryDirectory() as tmp:
        cfg = Config(name="bench", contact=ContactConfig(kind="rigid"),
                     sim=SimConfig(engine=engine)).validate()
        b = build(cfg, Path(tmp))
        b.plant.reset(b.init, sink=b.sink)
        tau = b.controller.torques(b.plant.sense(), b.reference.at(0))
        us = b.plant.bare_step_us(tau, int(seconds / cfg.dt))
        b.plant.close()
    return us


PARTS = ("sense", "pad", "model", "qref", "P1", "P2_P3", "residual", "record", "apply",
         "physics")
"""The parts of a control step the breakdown times (µs each, ``<part>_us`` columns)."""


class _Timing:
    """The timing hook of the real loop (:class:`bipedrl.experiment.loop.Loop`'s ``clock``)
    plus timers around the pieces inside its phases: the pad law inside ``sense``, the model
    update, q_ref (the footholds step, :meth:`~bipedrl.control.qref.FootholdQRef.reference`),
    P1 and P2 + P3 inside ``control``, ``apply`` (torques and pad forces into the engine) and
    ``physics`` (``stepSimulation`` / ``mj_step2``) inside ``step``.

    Each piece is timed where the real loop calls it, once a step: with q_ref the controller
    updates the model itself before q_ref (P1 built with ``update_model=False``), so the
    model's own ``update`` is timed there; without it P1 is told not to and the model is
    updated just before P1 (the order of the real loop)."""

    def __init__(self) -> None:
        self.laps = dict.fromkeys(("begin", "sense", "control", "record", "step", "fallen"), 0.0)
        self.parts = dict.fromkeys(PARTS, 0.0)
        self.t = time.perf_counter()
        self.steps = 0

    def __call__(self, phase: str) -> None:
        t = time.perf_counter()
        self.laps[phase] += t - self.t
        self.t = t
        if phase == "fallen":
            self.steps += 1

    def timed(self, part: str, fn):
        pc, parts = time.perf_counter, self.parts

        def wrapper(*a, **kw):
            t0 = pc()
            out = fn(*a, **kw)
            parts[part] += pc() - t0
            return out

        return wrapper

    def instrument(self, b) -> None:
        """Wrap the pieces of a built run (:class:`bipedrl.experiment.build.Built`)."""
        plant, ctrl = b.plant, b.controller
        if plant.pad is not None:
            plant.pad.forces = self.timed("pad", plant.pad.forces)
        plant.send = self.timed("apply", plant.send)
        plant.advance = self.timed("physics", plant.advance)
        model = getattr(ctrl.P1, "model", None)
        qref = ctrl.qref
        if qref is not None:  # the controller updates the model, then solves q_ref, then P1
            qref.model.update = self.timed("model", qref.model.update)
            qref.reference = self.timed("qref", qref.reference)
            ctrl.P1.torques = self.timed("P1", ctrl.P1.torques)
        elif model is not None and hasattr(ctrl.P1, "update_model"):  # computed torque
            ctrl.P1.update_model = False
            update, torques = self.timed("model", model.update), self.timed("P1", ctrl.P1.torques)

            def p1(s, ref):
                update(s)
                return torques(s, ref)

            ctrl.P1.torques = p1
        else:  # the stand-in PD updates the model inside P1
            ctrl.P1.torques = self.timed("P1", ctrl.P1.torques)
        if ctrl.P2 is not None:
            ctrl.P2.torques = self.timed("P2_P3", ctrl.P2.torques)
        if ctrl.P3 is not None:  # through q_ref P3 computes its wrench only
            if qref is not None:
                ctrl.P3.update = self.timed("P2_P3", ctrl.P3.update)
            else:
                ctrl.P3.torques = self.timed("P2_P3", ctrl.P3.torques)
        if ctrl.residual is not None:  # the policy (observe + MLP + offsets)
            ctrl.residual.apply = self.timed("residual", ctrl.residual.apply)

    def result(self) -> dict[str, float]:
        n = max(self.steps, 1)
        out = {k: v / n * 1e6 for k, v in self.parts.items()}
        out["sense"] = (self.laps["sense"] - self.parts["pad"]) / n * 1e6
        out["record"] = self.laps["record"] / n * 1e6
        return out


def _breakdown(cfg: Config) -> dict[str, float]:
    """µs per step of each part of the real loop, through its timing hook (see
    :class:`_Timing`). The loop's remainder (support detection, the nominal reference, fall
    checks, batches to the recorder) is ``other_us`` in the table."""
    from bipedrl.experiment.run import run

    timing = _Timing()
    with tempfile.TemporaryDirectory() as tmp:
        run(cfg, Path(tmp), clock=timing, on_built=timing.instrument)
    return timing.result()


def _loop(cfg: Config) -> tuple[float, dict]:
    from bipedrl.experiment.run import run

    with tempfile.TemporaryDirectory() as tmp:
        s = run(cfg, Path(tmp))
    return float(s["loop_us_per_step"]), s


CASES = [
    ("loop/rigid/stand_pd", ["experiment=stand", "contact=rigid"]),
    ("loop/footpad/stand_pd", ["experiment=stand"]),
    ("loop/footpad/tracking (flat_halfstep)", ["experiment=flat_halfstep"]),
    ("loop/footpad/tracking + model-error observer (flat_halfstep)",
     ["experiment=flat_halfstep", "controller.observer_tau=0.05"]),
    ("loop/footpad/tracking_rl (flat_halfstep)", ["experiment=flat_halfstep",
                                                  "controller=tracking_rl"]),
    ("loop/footpad/hybrid (flat_halfstep)", ["experiment=flat_halfstep", "controller=hybrid"]),
    ("loop/footpad/GARIC tick 1 ms (slope_ssp_learn)", ["experiment=slope_ssp_learn",
                                                        "episodes=1"]),
    # issue 11: hybrid is P1(q_ref) + P2 + P3 with the footholds q_ref (analytic IK every step)
    ("loop/footpad/hybrid, no q_ref (flat_halfstep)", ["experiment=flat_halfstep",
                                                       "controller=hybrid",
                                                       "controller.qref=false"]),
    ("loop/footpad/tracking + q_ref footholds (flat_halfstep)",
     ["experiment=flat_halfstep", "controller.qref=true"]),
    # issue 28: hybrid + the shipped residual policy (numpy actor at 50 Hz): residual_us
    ("loop/footpad/hybrid_residual (flat_halfstep)",
     ["experiment=flat_halfstep", "controller=hybrid_residual"]),
]
ENGINE_CASES = (
    "loop/rigid/stand_pd", "loop/footpad/stand_pd", "loop/footpad/tracking (flat_halfstep)",
    "loop/footpad/hybrid (flat_halfstep)",
)
"""The cases also run on MuJoCo (the others differ from these in the controller only)."""
SPEEDUP_CASE = "loop/footpad/hybrid (flat_halfstep)"
"""The case of the speed-up line: the hybrid loop (issue 29's goal: MuJoCo >= 1.5x)."""
RATIO_CASE = "loop/footpad/tracking (flat_halfstep)"
"""The full loop of the ratio line: footpad, sensing, model, P1 and recording (issue 5's
definition); the compensated mixes after it cost what their terms add."""


def engines() -> list[str]:
    """The engines to bench: PyBullet, and MuJoCo when it is installed."""
    import importlib.util

    return ["pybullet"] + (["mujoco"] if importlib.util.find_spec("mujoco") else [])


def cases(engine_list: list[str] | None = None) -> list[tuple[str, str, Config]]:
    """(engine, case name, config) of every case to run."""
    out = []
    for engine in engine_list or engines():
        out += [(engine, name, compose([*ov, f"sim={engine}"])) for name, ov in CASES
                if engine == "pybullet" or name in ENGINE_CASES]
    return out


def _prepare(cfg: Config, seconds: float) -> Config:
    """A case's config as benched: ``seconds`` of standing, or the gait's own length; no
    progress bar."""
    cfg.duration = seconds if cfg.gait.kind == "stand" else 0.0
    cfg.recording.progress = "off"
    return cfg.validate()


def _paired(cfgs: list[Config], repeats: int) -> list[float]:
    """µs per step of the real loop of each of ``cfgs``, run in turn ``repeats`` times (the
    runs of one round in the same seconds): each config's minimum."""
    loops: list[list[float]] = [[] for _ in cfgs]
    for _ in range(repeats):
        for out, cfg in zip(loops, cfgs, strict=True):
            out.append(_loop(cfg)[0])
    return [min(x) for x in loops]


REPEATS = 5
"""Each figure is the minimum over this many repeats: on a shared virtual machine the noise
(other processes, CPU steal) only ever adds time."""


def bench(seconds: float = 2.0, out_dir: Path | str = "runs/bench",
          engine_list: list[str] | None = None) -> pd.DataFrame:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    bares: dict[str, list[float]] = {}
    for engine, name, cfg in cases(engine_list):
        _prepare(cfg, seconds)
        # The bare step is measured next to each loop run, not once at the start: on a
        # shared virtual machine the speed drifts by ±50 % over minutes, and a ratio of two
        # figures taken at different times measures the drift.
        loops, bare_c = [], []
        for _ in range(REPEATS):
            bare_c.append(_bare_step(seconds / 2, engine))
            loops.append(_loop(cfg)[0])
        bares.setdefault(engine, []).extend(bare_c)
        total, bare = min(loops), min(bare_c)
        runs = [_breakdown(cfg) for _ in range(REPEATS)]
        parts = {k: min(r[k] for r in runs) for k in runs[0]}
        rows.append({"engine": engine, "case": name, "us_per_step": total, "bare_us": bare,
                     "ratio_to_bare": total / bare, "real_time_factor": 1e6 / total / 1000,
                     **{f"{k}_us": v for k, v in parts.items()},
                     "other_us": max(0.0, total - sum(parts.values()))})
    for i, (engine, bare_c) in enumerate(bares.items()):
        b = min(bare_c)
        step = "stepSimulation" if engine == "pybullet" else "mj_step"
        rows.insert(i, {"engine": engine, "case": f"bare_step (rigid, {step} only)",
                        "us_per_step": b, "bare_us": b, "ratio_to_bare": 1.0,
                        "real_time_factor": 1e6 / b / 1000})
    df = pd.DataFrame(rows)
    df.to_csv(out_dir / "bench.csv", index=False)
    md = _markdown(df)
    (out_dir / "bench.md").write_text(md + "\n")
    print(md)
    loop: dict[tuple[str, str], dict] = {(str(r["engine"]), str(r["case"])): r for r in rows}
    full = loop.get(("pybullet", RATIO_CASE))
    if full is not None:
        print(f"loop/bare_step ratio: {full['ratio_to_bare']:.2f}")
    pair = [(e, n, c) for e, n, c in cases(engine_list) if n == SPEEDUP_CASE]
    if len(pair) == 2:  # both engines: their loops alternated, in the same minutes
        pb_us, mj_us = _paired([_prepare(c, seconds) for _, _, c in pair], REPEATS)
        line = (f"MuJoCo speed-up, {SPEEDUP_CASE}: {pb_us / mj_us:.2f}x (PyBullet "
                f"{pb_us:.1f} us, MuJoCo {mj_us:.1f} us a step, alternating, min of {REPEATS})")
        print(line)
        with open(out_dir / "bench.md", "a") as f:
            f.write(f"\n{line}\n")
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
