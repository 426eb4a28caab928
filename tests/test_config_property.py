"""Property over the config schema (issue 14): for every typed key of :class:`Config`, a value
drawn from NaN, ±inf, 0, negative, huge and the wrong type either stops with a one-line error
that names the key (``bipedrl run`` then exits 2 before anything runs), or the run ends
completed or fell with finite numbers in summary.csv. No traceback, no hang.

Validation is checked on every draw, the way ``bipedrl run`` checks an override (the value
merged into the composed ``experiment=stand`` config, then :func:`~bipedrl.config.to_typed`,
messages as :func:`bipedrl.cli._one_line` prints them), without simulating. The values that
pass are then simulated, a few per test run (0.05 s of ``stand`` each), drawn by hypothesis
from those that pass.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import typing
from pathlib import Path

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bipedrl.config import Config, ConfigError, register, to_typed

BAD: dict[str, list[str]] = {
    "float": ["nan", "inf", "-inf", "0", "-1", "1e300", "abc"],
    "int": ["0", "-1", "4611686018427387904", "abc", "1.5", "nan"],
    "bool": ["abc", "nan", "-1", "1e300"],
    "str": ["0", "-1", "nan", "''", "1e300"],
    "list": ["[nan]", "[inf]", "[-1]", "[0]", "[1e300]", "abc", "[abc]"],
}
"""Values drawn for each kind of key (as typed on the command line)."""


def _kind(t: object) -> str:
    if typing.get_origin(t) is list:
        return "list"
    if t is float or (typing.get_origin(t) in (typing.Union, getattr(__import__("types"),
                                                                         "UnionType", None))
                      and float in typing.get_args(t)):
        return "float"
    return {int: "int", bool: "bool", str: "str"}.get(t, "other")  # type: ignore[call-overload]


def _fields(cls: type, prefix: str = "") -> list[tuple[str, str]]:
    """(dotted key, kind) of every typed leaf of the schema (pushes: the list itself)."""
    hints = typing.get_type_hints(cls, vars(sys.modules[cls.__module__]))
    out: list[tuple[str, str]] = []
    for f in dataclasses.fields(cls):
        t = hints[f.name]
        if dataclasses.is_dataclass(t):
            out += _fields(t, f"{prefix}{f.name}.")  # type: ignore[arg-type]
        else:
            out.append((f"{prefix}{f.name}", _kind(t)))
    return out


FIELDS = _fields(Config)
CASES = sorted({(k, v) for k, kind in FIELDS for v in BAD.get(kind, [])})


def test_every_key_is_drawn() -> None:
    assert len(FIELDS) > 100
    assert all(kind in BAD for _, kind in FIELDS), [f for f in FIELDS if f[1] not in BAD]


@pytest.fixture(scope="module")
def base():
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from bipedrl.config import conf_dir

    register()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["experiment=stand"])
    GlobalHydra.instance().clear()
    return cfg


_VERDICTS: dict[tuple[str, str], bool | str] = {}


def verdict(base, key: str, value: str) -> Config | str:
    """The typed config with ``key=value``, or the one-line error ``bipedrl run`` prints."""
    from omegaconf import OmegaConf

    from bipedrl.cli import _one_line

    override = f"{key}={value}"
    old = OmegaConf.select(base, key)
    if OmegaConf.is_config(old):  # a list node is changed in place by update: keep a copy
        old = OmegaConf.to_container(old)
    try:  # set in place and put back: a merge deep-copies the whole config (3x slower)
        OmegaConf.update(base, key, OmegaConf.select(OmegaConf.from_dotlist([override]), key),
                         merge=False)
        return to_typed(base)
    except ConfigError as e:
        return str(e)
    except Exception as e:  # what check_overrides turns into an OverrideError
        return _one_line(e, [override])
    finally:
        OmegaConf.update(base, key, old, merge=False)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=st.sampled_from(CASES))
def test_bad_values_stop_in_one_line_naming_the_key(base, case: tuple[str, str]) -> None:
    key, value = case
    v = verdict(base, key, value)
    _VERDICTS[case] = isinstance(v, Config)
    if isinstance(v, Config):
        return  # accepted: simulated below
    assert "\n" not in v and v.strip(), v
    assert key.split(".")[-1] in v, f"{key}={value}: {v}"


def accepted_case(base, case: tuple[str, str]) -> bool:
    if case not in _VERDICTS:
        _VERDICTS[case] = isinstance(verdict(base, *case), Config)
    return bool(_VERDICTS[case])


@pytest.fixture(scope="module")
def accepted(base) -> list[tuple[str, str]]:
    """Every case of the grid that validation lets through (the whole grid, once)."""
    return [c for c in CASES if accepted_case(base, c)]


def test_the_accepted_values_are_few_and_harmless_kinds(accepted) -> None:
    """Only zeros, small negatives and strings pass (huge, NaN and ±inf never do, but for +inf
    where it means "no limit", validate.INF_OK: a learner's clamp that is off by default)."""
    from bipedrl.validate import INF_OK

    assert accepted
    for key, value in accepted:
        if value == "inf" and key in INF_OK:
            continue
        assert value not in ("nan", "inf", "-inf", "1e300", "-1e300", "[nan]", "[inf]",
                             "[1e300]") or dict(FIELDS)[key] == "str", (key, value)


@settings(max_examples=4, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_accepted_values_run_to_completed_or_fell(base, accepted, tmp_path_factory,
                                                  data) -> None:
    from bipedrl.experiment.run import run

    key, value = data.draw(st.sampled_from(accepted))
    cfg = verdict(base, key, value)
    assert isinstance(cfg, Config)
    cfg.duration = 0.05
    cfg.recording.progress = "off"
    out = tmp_path_factory.mktemp("accepted")
    s = run(cfg.validate(), Path(out), in_process_writer=True)
    assert s["status"] in ("completed", "fell"), (key, value, s["status"])
    row = pd.read_csv(Path(out) / "summary.csv").iloc[0]
    for col, x in row.items():
        if isinstance(x, float):
            assert not math.isinf(x), (key, value, col)
    assert math.isfinite(row["duration_s"]) and math.isfinite(row["robot_mass_kg"])
    if s["status"] == "completed":  # a robot that fell off its feet may have no ZMP: empty
        for col in ("zmp_err_rms_x", "zmp_err_rms_y", "zmp_err_max", "dq_rms_final"):
            assert math.isfinite(row[col]), (key, value, col)


def test_the_run_yaml_is_omegaconfs() -> None:
    """:func:`~bipedrl.config.to_yaml` (the config in log.mcap, made from the dataclasses for
    start-up, issue 26) writes what ``OmegaConf.to_yaml(OmegaConf.structured(cfg))`` writes:
    every experiment's config, and one whose float fields and float lists hold ints, whose
    optional float is None, with a push and odd strings."""
    from omegaconf import OmegaConf

    from bipedrl.config import Push, compose, conf_dir, to_yaml

    cfgs = [compose([f"experiment={p.stem}"]) for p in sorted((conf_dir() / "experiment")
                                                               .glob("*.yaml"))]
    odd = Config(name="yes", duration=3, dt=1)  # type: ignore[arg-type]
    odd.disturbance.pushes = [Push(force=[1, 0, 2], start=1)]  # type: ignore[list-item, arg-type]
    odd.disturbance.dq0_paper = [0, 1]  # type: ignore[list-item]
    odd.recording.progress = "1.5"
    odd.gait.halfstep_ds_tail = 1  # type: ignore[assignment]  # float | None
    cfgs.append(odd)
    for cfg in cfgs:
        assert to_yaml(cfg) == OmegaConf.to_yaml(OmegaConf.structured(cfg)), cfg.name
    assert "duration: 3.0" in to_yaml(odd) and "progress: '1.5'" in to_yaml(odd)
    assert "halfstep_ds_tail: 1.0" in to_yaml(odd)
