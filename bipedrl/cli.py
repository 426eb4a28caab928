"""``bipedrl run | report | bench | paper | train`` — the command line.

Hydra has no subcommands, so ``main`` dispatches on ``argv[1]``: ``run`` (and ``train``)
hands the rest of the arguments to a Hydra app (``-m`` for sweeps, ``--help``, ``--cfg job``
work as usual); ``report``, ``bench`` and ``paper`` are plain argparse commands.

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

USAGE = """usage: bipedrl <command> [args]   (bipedrl --version: the installed version)

commands:
  run     [overrides] [-m] [--overwrite]
                             run an experiment (a Hydra app: `bipedrl run --help`);
                             --overwrite replaces a named, non-empty run folder
                             e.g. bipedrl run experiment=stand seed=1
                                  bipedrl run -m experiment=stand seed=0,1
  report  RUN_DIR [...]      figures/*.png + report.md from run folders (or a multirun folder)
  bench   [--seconds S]      speed of each part of the control loop, printed and saved
  paper   [--keep] [--sweep DIR]  run the experiments behind docs/results.md, write it
  train   [overrides] [-m]   train a residual policy (stable-baselines3, the `rl` extra)
                             e.g. bipedrl train experiment=train_residual algo=ppo seed=0
                                  total_steps=200000
"""

RUN_HELP = """bipedrl run [overrides] [-m] [--overwrite] [--config-dir DIR]

  --overwrite       replace a named, non-empty run folder (hydra.run.dir / hydra.sweep.dir);
                    only a bipedrl output folder is deleted
  --config-dir DIR  add your own options: DIR/experiment/NAME.yaml (starting with
                    '# @package _global_') runs as experiment=NAME; a name of a built-in
                    option is refused
Hydra's help follows.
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


_VALUE_FLAGS = ("--config-dir", "-cd", "--config-path", "-cp", "--config-name", "-cn",
                "--cfg", "-c", "--package", "-p", "--experimental-rerun")
"""Hydra's flags that take the next argument as their value."""


def _flag_values(args: list[str], *names: str) -> list[str]:
    out = []
    for i, a in enumerate(args):
        for n in names:
            if a == n and i + 1 < len(args):
                out.append(args[i + 1])
            elif a.startswith(n + "="):
                out.append(a.split("=", 1)[1])
    return out


def _plain_overrides(args: list[str]) -> list[str]:
    """The ``key=value`` arguments of ``args`` (not a flag, nor the value of one)."""
    skip = {i + 1 for i, a in enumerate(args) if a in _VALUE_FLAGS}
    return [a for i, a in enumerate(args) if "=" in a and not a.startswith("-")
            and i not in skip]


def user_config_dirs(args: list[str], given: bool = True) -> tuple[list[Path], list[str]]:
    """(the user's config folders: ``--config-dir`` / ``-cd`` and the ``file://`` entries of
    ``hydra.searchpath=[...]``; the override that puts them on Hydra's search path when
    composing here: all of them, or with ``given=False`` only the ``--config-dir`` ones and
    only when no ``hydra.searchpath`` was given, which the caller passes on itself)."""
    cdirs = [Path(d).expanduser().absolute() for d in _flag_values(args, "--config-dir", "-cd")]
    dirs = list(cdirs)
    entries: list[str] = []
    for a in _plain_overrides(args):
        if a.split("=", 1)[0].lstrip("+~") == "hydra.searchpath":
            for item in a.split("=", 1)[1].strip("[]").split(","):
                item = item.strip().strip("'\"")
                entries.append(item)
                if item.startswith("file://"):
                    dirs.append(Path(item[len("file://"):]).expanduser().absolute())
                elif item and "://" not in item:
                    dirs.append(Path(item).expanduser().absolute())
    if not given:
        entries = [] if entries else [f"file://{d}" for d in cdirs]
    else:
        entries += [f"file://{d}" for d in cdirs]
    return dirs, [f"hydra.searchpath=[{','.join(entries)}]"] if entries else []


def _package_header(path: Path) -> str | None:
    """The ``# @package`` value at the head of a YAML file (Hydra reads it from the comments
    before the first key), or None."""
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        text = line.strip()
        if not text:
            continue
        if not text.startswith("#"):
            return None
        body = text.lstrip("#").strip()
        if body.startswith("@package"):
            return body[len("@package"):].strip()
    return None


def _defaults_of(data: object) -> list[tuple[str, str]]:
    """(group, option) of the ``defaults`` list of a parsed YAML file (``override /g: x``,
    ``/g: x`` and ``g: x`` entries)."""
    out = []
    items = data.get("defaults", []) if isinstance(data, dict) else []
    for item in items if isinstance(items, list) else []:
        if isinstance(item, dict):
            for k, v in item.items():
                g = str(k).removeprefix("override").strip().lstrip("/")
                if isinstance(v, str):
                    out.append((g, v))
    return out


def check_user_configs(dirs: list[Path], selected: list[tuple[str, str]]) -> None:
    """One line (:class:`OverrideError`) naming the file for: a user config folder that is
    not a folder or holds a file with the name of a built-in option or config (Hydra would
    silently use the built-in one), and, for the user's files that ``selected`` (group, option)
    picks (and their own defaults pick): a YAML syntax error, or a ``# @package`` header that
    puts an experiment's keys anywhere but the root (or any file's keys outside the schema)."""
    import yaml

    from bipedrl.config import conf_dir, group_options

    root_keys = set(_schema_keys([]))
    for d in dirs:
        if not d.is_dir():
            raise OverrideError(f"--config-dir {d}: not a folder")
        if d.resolve() == conf_dir().resolve():
            continue
        if (d / "config.yaml").is_file():
            raise OverrideError(f"{d / 'config.yaml'}: has the name of bipedrl's primary config "
                                f"({conf_dir() / 'config.yaml'}), which is used instead; "
                                "rename it (a folder holds options: experiment/NAME.yaml, ...)")
        for group in GROUPS:
            for f in sorted((d / group).glob("*.yaml")):
                if f.stem in group_options(group):
                    raise OverrideError(
                        f"{f}: has the name of the built-in {group} '{f.stem}' "
                        f"({conf_dir() / group / f.name}), which Hydra would use instead; "
                        "rename your file")
    todo, seen = list(selected), set()
    while todo:
        group, option = todo.pop()
        files = [d / group / f"{option}.yaml" for d in dirs if d.resolve() != conf_dir().resolve()]
        for f in files:
            if (group, option) in seen or not f.is_file():
                continue
            seen.add((group, option))
            try:
                data = yaml.safe_load(f.read_text(encoding="utf-8"))
            except yaml.YAMLError as e:
                mark = getattr(e, "problem_mark", None)
                where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
                what = getattr(e, "problem", None) or str(e).splitlines()[0]
                raise OverrideError(f"{f}: YAML syntax error{where}: {what}") from None
            except (OSError, UnicodeDecodeError) as e:
                raise OverrideError(f"{f}: cannot be read: {e}") from None
            pkg = _package_header(f)
            target = group if pkg in (None, "_group_", "_here_") else (
                "" if pkg == "_global_" else pkg.replace("_group_", group))
            if group == "experiment" and target != "":
                raise OverrideError(f"{f}: an experiment file must start with "
                                    f"'# @package _global_' (it has "
                                    f"{repr('# @package ' + pkg) if pkg else 'no header'})")
            head = target.split(".")[0]
            if pkg is not None and head and head not in root_keys and head not in GROUPS:
                raise OverrideError(f"{f}: '# @package {pkg}' puts its keys under '{target}', "
                                    f"which is not a config key; valid: _global_, _group_ "
                                    f"or one of {', '.join(sorted(root_keys))}")
            todo += _defaults_of(data)


def _parse_error(text: str, e: BaseException) -> str:
    """Hydra's override syntax error for ``text`` in one line, every hint kept (the caret line
    becomes the character it points at)."""
    lines = [ln for ln in str(e).splitlines() if ln.strip()]
    head = lines[0] if lines else type(e).__name__
    parts = [head]
    for ln in lines[1:]:
        if set(ln.strip()) == {"^"}:
            col = ln.index("^") - (len(head) - len(text))
            if 0 <= col < len(text):
                parts.append(f"at character {col + 1} ({text[col]!r}): quote a value that "
                             "holds such characters (key='value')")
        else:
            parts.append(ln.strip())
    return "; ".join(parts)


def check_overrides(args: list[str], resolved: dict | None = None) -> list[str]:
    """Raise :class:`OverrideError` (one line) for a bad override in ``args`` (or a bad file in
    the user's config folders, :func:`check_user_configs`); return the task overrides with the
    first value of each sweep. ``resolved``: a dict that receives the first combination's
    config with its ``hydra`` node (key ``"cfg"``; composed with the ``hydra…`` arguments), so
    that the output folder is resolved from this one composition
    (:func:`bipedrl.rundir.claim_output`) instead of another, and its typed config (key
    ``"typed"``), which a single run then runs (:func:`_compose_once`; issue 26: start-up)."""
    import copy

    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from omegaconf import open_dict, read_write

    from bipedrl.config import ConfigError, conf_dir, group_options, register, to_typed

    register()
    plain = _plain_overrides(args)  # not the values of --cfg/--package/--config-dir flags
    dirs, search = user_config_dirs(args)
    parser = OverridesParser.create()
    parsed = []
    for text in plain:
        try:
            parsed += parser.parse_overrides([text])
        except Exception as e:  # syntax error
            raise OverrideError(f"cannot parse overrides: {_parse_error(text, e)}") from None
    if dirs:
        picked = [(ov.key_or_group, v) for ov, text in zip(parsed, plain, strict=True)
                  if ov.key_or_group in GROUPS
                  for v in (list(ov.sweep_string_iterator()) if ov.is_sweep_override()
                            else [text.split("=", 1)[1]])]
        check_user_configs(dirs, picked)
    base: list[str] = []
    variants: list[tuple[str, list[str]]] = []
    for ov, text in zip(parsed, plain, strict=True):
        key = ov.key_or_group
        if key.startswith("hydra") or key.startswith("+hydra"):
            continue
        values = list(ov.sweep_string_iterator()) if ov.is_sweep_override() else [
            text.split("=", 1)[1]]
        if key in GROUPS:
            valid = sorted({*group_options(key),
                            *(p.stem for d in dirs for p in (d / key).glob("*.yaml"))})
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
    hydra_args = [a for a in plain
                  if a.split("=", 1)[0].lstrip("+~").startswith(("hydra.", "hydra/"))
                  and a.split("=", 1)[0].lstrip("+~") != "hydra.searchpath"]  # in ``search``
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        for i, combo in enumerate(combos):
            try:
                if i == 0 and resolved is not None:  # with the hydra node: the run folder
                    full = compose(config_name="config",
                                   overrides=[*combo, *hydra_args, *search],
                                   return_hydra_config=True)
                    resolved["cfg"] = full
                    cfg = copy.deepcopy(full)  # the task's part, still of the schema's type
                    with read_write(cfg), open_dict(cfg):  # (a masked copy is a plain dict,
                        del cfg["hydra"]  # which to_typed merges into the schema: ≈ 70 ms)
                    resolved["typed"] = to_typed(cfg)
                else:
                    cfg = compose(config_name="config", overrides=[*combo, *search])
                    to_typed(cfg)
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
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    return "; ".join(lines) if lines else msg  # one line, every part of it kept


def _run(argv: list[str]) -> int:
    """``bipedrl run``; a single run's set-up runs without the cyclic garbage collector
    (:func:`_collect_from_here`)."""
    import gc

    collecting = gc.isenabled()
    if not any(a in ("-m", "--multirun") for a in argv):
        gc.disable()
    try:
        return _run_command(argv, collecting)
    finally:
        if collecting:
            gc.enable()


def _collect_from_here(collecting: bool) -> None:
    """End of a single run's set-up (the run is built, the recorder not yet forked): freeze
    what the set-up made and turn the collector back on (issue 26: start-up).

    The set-up makes ≈ 130 000 objects that live to the end (modules, Numba's types, the
    model, the gait); Python's collector went through all of them at each full collection
    (three during the set-up, one at exit), ≈ 0.3 s of CPU by its own count, 0.7–0.8 s of
    the run's CPU measured in alternating runs on the loaded two-core machine.
    Frozen (``gc.freeze``), they are left out of every later collection, the exit's and the
    recorder child's (forked next, it inherits the frozen set). The set-up's own cyclic
    garbage (OmegaConf's nodes) stays with them: ≈ 2.5 MB of resident memory. Not for a
    sweep, whose jobs would each add theirs."""
    import gc

    if collecting:
        gc.freeze()
        gc.enable()


def _run_command(argv: list[str], collecting: bool) -> int:
    import hydra
    from omegaconf import DictConfig

    from bipedrl import rundir
    from bipedrl.config import conf_dir, register

    overwrite = "--overwrite" in argv  # bipedrl's own flag (rundir.py), not Hydra's
    argv = [a for a in argv if a != "--overwrite"]
    multirun = any(a in ("-m", "--multirun") for a in argv)
    folder: Path | None = None
    helping = any(a in ("--help", "-h", "--hydra-help") for a in argv)
    if helping:  # Hydra's help knows nothing of bipedrl's own flag
        print(RUN_HELP)
    # --cfg / --info print the config instead of running: checked, but no folder is claimed
    printing = any(a in ("--info", "-c") or a.startswith("--cfg") for a in argv)
    once: dict | None = None  # the composition checked here, handed to Hydra's run
    if not helping:
        try:
            resolved: dict = {}
            base = check_overrides(argv, resolved)
            if not printing:
                _, search = user_config_dirs(argv, given=False)
                given = argv
                argv, folder = rundir.claim_output(argv, [*base, *search], multirun,
                                                   overwrite, conf_dir(), resolved.get("cfg"))
                if not multirun:
                    once = _compose_once(given, argv, base, resolved)
        except (OverrideError, rundir.RunDirError) as e:
            print(f"bipedrl run: error: {e}", file=sys.stderr)
            return 2
    register()
    _known_mode(argv)

    @hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")
    def app(cfg: DictConfig) -> None:
        import logging

        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        from bipedrl.config import to_typed
        from bipedrl.recording.summary import write_setup_summary

        hc = HydraConfig.get()
        typed = once["typed"] if once is not None and once["used"] else to_typed(cfg)
        multirun = hc.mode == RunMode.MULTIRUN
        out = Path(hc.runtime.output_dir)
        logging.getLogger("bipedrl").info("run folder: %s", out)
        try:
            from bipedrl.sim.quiet import import_pybullet

            if typed.sim.engine != "mujoco":  # a MuJoCo run does not load PyBullet (issue 29)
                import_pybullet()  # issue 15: PyBullet's "build time" banner kept off the console
            from bipedrl.experiment.run import run  # imports the simulator, compiles kernels
        except KeyboardInterrupt:
            write_setup_summary(typed, out, "interrupted", 0.0)  # every run folder has one
            raise
        try:
            summary = run(typed, out, multirun=multirun, on_built=None if multirun else (
                lambda _: _collect_from_here(collecting)))
        except Exception as e:  # summary.csv says error; one line here, the traceback in the log
            _log_failure(out, e)
            return
        from bipedrl.recording.summary import status_line  # the run's last line

        logging.getLogger("bipedrl").info(status_line(summary, out))
        if summary["status"] == "interrupted":
            raise KeyboardInterrupt

    sys.argv = ["bipedrl", *argv]
    try:
        app()
    finally:
        _PREPARED.clear()  # taken, or not asked for: never left for another run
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
    (``total_steps=N`` is short for ``train.total_steps=N``; the experiment defaults to
    ``train_residual``). The overrides are checked and the run folder claimed as for ``run``."""
    import hydra
    from omegaconf import DictConfig

    from bipedrl import rundir
    from bipedrl.config import conf_dir, register

    overwrite = "--overwrite" in argv
    argv = [a for a in argv if a != "--overwrite"]
    argv = [f"train.{a}" if a.startswith("total_steps=") else a for a in argv]
    if not any(a.startswith("experiment=") for a in argv):
        argv = ["experiment=train_residual", *argv]
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        print("bipedrl train: error: stable-baselines3 is not installed (pip install "
              "'bipedrl[rl]')", file=sys.stderr)
        return 2
    multirun = any(a in ("-m", "--multirun") for a in argv)
    if not any(a in ("--help", "-h", "--hydra-help", "--info", "-c") or a.startswith("--cfg")
               for a in argv):
        try:
            resolved: dict = {}
            base = check_overrides(argv, resolved)
            _, search = user_config_dirs(argv, given=False)
            argv, _ = rundir.claim_output(argv, [*base, *search], multirun, overwrite,
                                          conf_dir(), resolved.get("cfg"))
        except (OverrideError, rundir.RunDirError) as e:
            print(f"bipedrl train: error: {e}", file=sys.stderr)
            return 2
    register()
    _known_mode(argv)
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


def _known_mode(argv: list[str]) -> None:
    """Skip the composition Hydra makes only to read ``hydra.mode`` (``Hydra.get_mode``): the
    config never sets it, so it is None and the ``-m`` flag decides, as here (issue 26:
    start-up; one composition ≈ 0.1–0.3 s). Not when the command line sets ``hydra.mode``."""
    if any(a.lstrip("+~").startswith("hydra.mode=") for a in argv):
        return
    from hydra._internal.hydra import Hydra

    def get_mode(self, config_name, overrides):  # noqa: ANN001, ARG001 - Hydra's signature
        return None  # what Hydra's own finds when no config sets hydra.mode

    Hydra.get_mode = get_mode  # type: ignore[method-assign]  # _run_app: -m decides, as before


_PREPARED: list[dict] = []
"""The composition :func:`_compose_once` prepared for Hydra's next run (at most one)."""


def _compose_once(given: list[str], final: list[str], base: list[str],
                  resolved: dict) -> dict | None:
    """Hand the config :func:`check_overrides` composed (and typed) to Hydra's run, which would
    compose it again (issue 26: start-up; a composition and its typing ≈ 0.15 s of CPU).

    Only for a plain single run: every argument of ``given`` (the command line) a ``key=value``
    that Hydra's composition reads as :func:`check_overrides` passed it (no flag, no
    ``hydra.searchpath`` or ``hydra.mode``, the task overrides as given). What Hydra's own
    composition of ``final`` (the arguments :func:`bipedrl.rundir.claim_output` made) adds is
    put in as it would: the claimed folder as ``hydra.run.dir``, ``hydra.mode`` RUN (the mode
    Hydra's ``_run_app`` appends), and the list of ``hydra…`` overrides in their order.
    Hydra's run then takes it (:func:`_take_prepared`) only if its overrides are exactly
    ``final`` and that mode, else composes as before. Returns the record (its ``typed``
    config; ``used`` once Hydra took it), or None."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode

    cfg = resolved.get("cfg")
    if cfg is None or "typed" not in resolved or any(
            a.startswith("-") or "=" not in a for a in given):
        return None

    def key_of(a: str) -> str:
        return a.split("=", 1)[0]

    hydra_given = [a for a in given if key_of(a).lstrip("+~").startswith(("hydra.", "hydra/"))]
    task = [a for a in given if not key_of(a).lstrip("+~").startswith(("hydra.", "hydra/"))]
    if task != base or any(key_of(a).lstrip("+~") in ("hydra.searchpath", "hydra.mode")
                           or key_of(a) != key_of(a).lstrip("+~") for a in hydra_given):
        return None
    claimed = final[-1]
    assert key_of(claimed) == "hydra.run.dir"  # after the last override: with no flag, last
    cfg.hydra.run.dir = OverridesParser.create().parse_override(claimed).value()
    cfg.hydra.mode = RunMode.RUN
    cfg.hydra.overrides.hydra = [*(a for a in hydra_given if key_of(a) != "hydra.run.dir"),
                                 claimed, "hydra.mode=RUN"]
    record = {"cfg": cfg, "overrides": [*final, "hydra.mode=RUN"], "typed": resolved["typed"],
              "used": False}
    _PREPARED[:] = [record]
    _install_take()
    return record


_REAL_COMPOSE: list = []


def _install_take() -> None:
    """Route Hydra's ``compose_config`` through :func:`_take_prepared` (once a process)."""
    from hydra._internal.hydra import Hydra

    if not _REAL_COMPOSE:
        _REAL_COMPOSE.append(Hydra.compose_config)
        Hydra.compose_config = _take_prepared  # type: ignore[method-assign]


def _take_prepared(self, config_name, overrides, run_mode,  # noqa: ANN001 - Hydra's signature
                   with_log_configuration=False, from_shell=True,  # noqa: ANN001
                   validate_sweep_overrides=True):  # noqa: ANN001
    """Hydra's ``Hydra.compose_config``, returning the prepared composition (and configuring
    logging as Hydra's does) when the run asks for exactly the one prepared."""
    import logging

    from hydra.types import RunMode

    record = _PREPARED[0] if _PREPARED else None
    if (record is None or run_mode != RunMode.RUN or config_name != "config"
            or list(overrides) != record["overrides"]):
        return _REAL_COMPOSE[0](self, config_name, overrides, run_mode, with_log_configuration,
                                from_shell, validate_sweep_overrides)
    _PREPARED.clear()
    record["used"] = True
    cfg = record["cfg"]
    if with_log_configuration:  # as Hydra.compose_config does
        import hydra._internal.hydra as hydra_module
        from hydra.core.utils import configure_log

        configure_log(cfg.hydra.hydra_logging, cfg.hydra.verbose)
        hydra_module.log = logging.getLogger(hydra_module.__name__)
        self._print_debug_info(config_name, overrides, run_mode)
    return cfg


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


def _paper(argv: list[str]) -> int:
    from bipedrl.paper import main as paper_main

    return paper_main(argv)


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("bipedrl")
    except metadata.PackageNotFoundError:  # run from a checkout that is not installed
        return "unknown (not installed)"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("--version", "-V"):
        print(f"bipedrl {_version()}")
        return 0
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(USAGE)
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    commands = {"run": _run, "report": _report, "bench": _bench, "paper": _paper,
                "train": _train}
    if cmd not in commands:
        print(f"bipedrl: unknown command '{cmd}'; choose one of: {', '.join(commands)}",
              file=sys.stderr)
        return 2
    from bipedrl.interrupts import StopOnce

    # the first Ctrl-C / SIGTERM stops the command; from then on (also after a run has put back
    # this handler) a later one only says it is stopping, until the exit below
    outer = StopOnce().install()
    try:
        code = commands[cmd](rest) or 0
        if outer.stopping:  # the interrupt was raised where Python only prints it ("Exception
            raise KeyboardInterrupt  # ignored in" a weakref callback or __del__): still one
        return code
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
