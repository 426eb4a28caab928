"""``bipedrl run | report | bench`` — the command line.

Hydra has no subcommands, so ``main`` dispatches on ``argv[1]``: ``run`` hands the
rest of the arguments to a Hydra app (``-m`` for sweeps, ``--help``, ``--cfg job``
work as usual); ``report`` and ``bench`` are plain argparse commands.

Before Hydra runs, every ``key=value`` override is checked against the typed schema
and the config groups (:func:`check_overrides`), so a typo, a wrong type or an
unknown option stops with one line naming the key and the valid choices, and a
non-zero exit status, before anything is simulated.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

USAGE = """usage: bipedrl <command> [args]

commands:
  run     [overrides] [-m] [--overwrite]
                             run an experiment (a Hydra app: `bipedrl run --help`);
                             --overwrite replaces a named, non-empty run folder
                             e.g. bipedrl run experiment=stand seed=1
                                  bipedrl run -m experiment=stand seed=0,1
  report  RUN_DIR [...]      figures/*.png + report.md from run folders (or a multirun folder)
  bench   [--seconds S]      speed of each part of the control loop, printed and saved
  train   [overrides] [-m]   train a residual policy (stable-baselines3, the `rl` extra)
                             e.g. bipedrl train experiment=train_residual algo=ppo seed=0
                                  total_steps=200000
"""

GROUPS = ("robot", "contact", "terrain", "gait", "controller", "algo", "experiment")


class OverrideError(ValueError):
    pass


def _schema_keys(path: list[str]) -> list[str]:
    """Field names of the schema dataclass at ``path`` (``[]`` = the root)."""
    import typing

    import bipedrl.config as c

    cls: type = c.Config
    for part in path:
        t = typing.get_type_hints(cls).get(part)
        if typing.get_origin(t) is list:  # a list of dataclasses (disturbance.pushes): its item
            t = typing.get_args(t)[0]
        if t is None or not dataclasses.is_dataclass(t):
            return []
        cls = t  # type: ignore[assignment]
    return [f.name for f in dataclasses.fields(cls)]


def check_overrides(args: list[str]) -> list[str]:
    """Raise :class:`OverrideError` (one line) for a bad override in ``args``; return the
    task overrides with the first value of each sweep."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from bipedrl.config import ConfigError, conf_dir, group_options, register, to_typed

    register()
    plain = [a for a in args if "=" in a and not a.startswith("-")]
    # drop the values of --cfg/--package/-c style flags
    parser = OverridesParser.create()
    try:
        parsed = parser.parse_overrides(plain)
    except Exception as e:  # syntax error
        raise OverrideError(f"cannot parse overrides: {str(e).splitlines()[0]}") from None
    base: list[str] = []
    variants: list[tuple[str, list[str]]] = []
    for ov, text in zip(parsed, plain, strict=True):
        key = ov.key_or_group
        if key.startswith("hydra") or key.startswith("+hydra"):
            continue
        values = list(ov.sweep_string_iterator()) if ov.is_sweep_override() else [
            text.split("=", 1)[1]]
        if key in GROUPS:
            valid = group_options(key)
            for v in values:
                if v not in valid:
                    raise OverrideError(f"{key}={v}: no such option; choose one of: "
                                        f"{', '.join(valid)}")
        base.append(f"{key}={values[0]}")
        variants.append((key, values))
    combos = [base]
    for i, (key, values) in enumerate(variants):
        for v in values[1:]:
            c = list(base)
            c[i] = f"{key}={v}"
            combos.append(c)
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        for combo in combos:
            try:
                to_typed(compose(config_name="config", overrides=combo))
            except ConfigError as e:
                raise OverrideError(str(e)) from None
            except Exception as e:
                raise OverrideError(_one_line(e, combo)) from None
    GlobalHydra.instance().clear()
    return base


def _one_line(e: BaseException, combo: list[str]) -> str:
    inner = e
    while inner.__cause__ is not None:
        inner = inner.__cause__
    msg = str(inner).splitlines()[0] if str(inner) else type(inner).__name__
    full_key = getattr(inner, "full_key", None)
    for line in str(inner).splitlines():
        if line.strip().startswith("full_key:"):
            full_key = line.split(":", 1)[1].strip()
    if full_key:
        parts = full_key.split(".")
        ov = next((c for c in combo if c.split("=")[0].lstrip("+~") == full_key), None)
        holder = next((c for c in combo if "=" in c and f"{parts[-1]}:" in c.split("=", 1)[1]),
                      None)
        if ov is None and holder is not None:  # a key inside a list item (a push entry)
            ov = holder
            parts = [*holder.split("=")[0].lstrip("+~").split("."), parts[-1]]
        ov = ov or full_key
        if "not in" in msg or "Could not override" in str(e):
            keys = _schema_keys(parts[:-1])
            valid = f"; valid keys{' under ' + '.'.join(parts[:-1]) if parts[:-1] else ''}: " \
                    f"{', '.join(keys)}" if keys else ""
            return f"{ov}: unknown key '{parts[-1]}'{valid}"
        return f"{ov}: {msg}"
    first = str(e).splitlines()[0]
    return first if first else msg


def _run(argv: list[str]) -> int:
    import hydra
    from omegaconf import DictConfig

    from bipedrl import rundir
    from bipedrl.config import conf_dir, register

    overwrite = "--overwrite" in argv  # bipedrl's own flag (rundir.py), not Hydra's
    argv = [a for a in argv if a != "--overwrite"]
    multirun = any(a in ("-m", "--multirun") for a in argv)
    folder: Path | None = None
    if not any(a in ("--help", "-h", "--hydra-help", "--info") or a.startswith("--cfg")
               or a == "-c" for a in argv):
        try:
            base = check_overrides(argv)
            argv, folder = rundir.claim_output(argv, base, multirun, overwrite, conf_dir())
        except (OverrideError, rundir.RunDirError) as e:
            print(f"bipedrl run: error: {e}", file=sys.stderr)
            return 2
    register()

    @hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")
    def app(cfg: DictConfig) -> None:
        import logging

        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        from bipedrl.config import to_typed
        from bipedrl.recording.summary import write_setup_summary

        hc = HydraConfig.get()
        typed = to_typed(cfg)
        multirun = hc.mode == RunMode.MULTIRUN
        out = Path(hc.runtime.output_dir)
        logging.getLogger("bipedrl").info("run folder: %s", out)
        try:
            from bipedrl.sim.quiet import import_pybullet

            import_pybullet()  # issue 15: PyBullet's "build time" banner kept off the console
            from bipedrl.experiment.run import run  # imports the simulator, compiles kernels
        except KeyboardInterrupt:
            write_setup_summary(typed, out, "interrupted", 0.0)  # every run folder has one
            raise
        try:
            summary = run(typed, out, multirun=multirun)
        except Exception as e:  # summary.csv says error; one line here, the traceback in the log
            _log_failure(out, e)
            return
        from bipedrl.recording.summary import status_line  # the run's last line

        logging.getLogger("bipedrl").info(status_line(summary, out))
        if summary["status"] == "interrupted":
            raise KeyboardInterrupt

    sys.argv = ["bipedrl", *argv]
    app()
    if folder is None:
        return 0
    failed = rundir.failed_jobs(folder, multirun)
    if failed and multirun:
        print(f"bipedrl run: error: {len(failed)} job(s) failed: {'; '.join(failed)}",
              file=sys.stderr)
    elif failed and not (folder / "summary.csv").is_file():
        print(f"bipedrl run: error: {folder}: no summary.csv written", file=sys.stderr)
    return 1 if failed else 0


def _train(argv: list[str]) -> int:
    """``bipedrl train``: a Hydra app like ``run`` whose job is :func:`bipedrl.learn.train.train`
    (``total_steps=N`` is short for ``train.total_steps=N``)."""
    import hydra
    from omegaconf import DictConfig

    from bipedrl.config import conf_dir, register

    argv = [f"train.{a}" if a.startswith("total_steps=") else a for a in argv]
    if not any(a.startswith("experiment=") for a in argv):
        argv = ["experiment=train_residual", *argv]
    if not any(a in ("--help", "-h") or a.startswith("--cfg") for a in argv):
        try:
            check_overrides(argv)
        except OverrideError as e:
            print(f"bipedrl train: error: {e}", file=sys.stderr)
            return 2
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("bipedrl train: error: stable-baselines3 is not installed (pip install "
              "'bipedrl[rl]')", file=sys.stderr)
        return 2
    register()
    failed: list[str] = []

    @hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")
    def app(cfg: DictConfig) -> None:
        import logging

        from hydra.core.hydra_config import HydraConfig

        from bipedrl.config import to_typed
        from bipedrl.learn.train import train

        out = Path(HydraConfig.get().runtime.output_dir)
        logging.getLogger("bipedrl").info("run folder: %s", out)
        try:
            s = train(to_typed(cfg), out)
        except Exception as e:
            _log_failure(out, e)
            failed.append(str(out))
            return
        logging.getLogger("bipedrl").info(
            "trained %d env steps in %.0f s | return %.1f → %.1f | ZMP error RMS %.1f → %.1f mm | "
            "run folder %s", s["total_steps"], s["wall_time_s"], s["return_first"],
            s["return_mean"], 1e3 * s["zmp_err_rms_first"], 1e3 * s["zmp_err_rms"], out)

    sys.argv = ["bipedrl", *argv]
    app()
    return 1 if failed else 0


def _log_failure(out: Path, e: BaseException) -> None:
    """One line on stderr naming the run folder and the cause; the traceback goes to the run's
    log file only."""
    import contextlib
    import traceback

    first = str(e).splitlines()[0] if str(e) else ""
    print(f"bipedrl run: error: {out}: {type(e).__name__}: {first}", file=sys.stderr)
    with contextlib.suppress(OSError), open(out / "bipedrl.log", "a") as f:
        traceback.print_exception(e, file=f)


def _report(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="bipedrl report",
                                description="Figures and report.md from run folders.")
    p.add_argument("run_dirs", nargs="+", type=Path,
                   help="run folders (with summary.csv) or a multirun folder")
    a = p.parse_args(argv)
    from bipedrl.report import ReportError, make_report

    for d in a.run_dirs:
        if not d.is_dir():
            print(f"bipedrl report: error: {d} is not a folder", file=sys.stderr)
            return 2
    for d in a.run_dirs:
        try:
            paths = make_report(d)
        except (FileNotFoundError, ReportError) as e:
            print(f"bipedrl report: error: {e}", file=sys.stderr)
            return 2
        for path in paths:
            print(path)
    return 0


def _bench(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="bipedrl bench",
                                description="µs per control step of each part of the loop.")
    p.add_argument("--seconds", type=float, default=2.0, help="simulated seconds per case")
    p.add_argument("--out", type=Path, default=Path("runs/bench"),
                   help="folder for bench.csv and bench.md")
    a = p.parse_args(argv)
    from bipedrl.bench import bench

    bench(a.seconds, a.out)
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    commands = {"run": _run, "report": _report, "bench": _bench, "train": _train}
    if cmd not in commands:
        print(f"bipedrl: unknown command '{cmd}'; choose one of: run, report, bench, train",
              file=sys.stderr)
        return 2
    from bipedrl.interrupts import StopOnce

    # the first Ctrl-C / SIGTERM stops the command; from then on (also after a run has put back
    # this handler) a later one only says it is stopping, until the exit below
    outer = StopOnce().install()
    try:
        return commands[cmd](rest) or 0
    except KeyboardInterrupt:  # the run folder (if any) already holds its summary
        import signal

        outer.stop()
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a later Ctrl-C: still exit status 130
        print(f"bipedrl {cmd}: interrupted", file=sys.stderr)
        return 130
    finally:
        if not outer.stopping:  # done (or failed) without an interrupt: the handler it found
            outer.restore()


if __name__ == "__main__":
    sys.exit(main())
