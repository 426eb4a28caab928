"""The plant stays behind its interface: outside ``bipedrl.sim`` no code reaches into a
plant's simulator handle (``.pb``) or its private fields (``._*``). Import rules (pybullet
only in sim, no import circle, ...) are import-linter contracts in pyproject.toml."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "bipedrl"


def _plant_accesses(tree: ast.AST) -> list[str]:
    bad = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Attribute):
            continue
        owner = node.value
        name = owner.attr if isinstance(owner, ast.Attribute) else getattr(owner, "id", "")
        if "plant" in name.lower() and (node.attr == "pb" or node.attr.startswith("_")):
            bad.append(f"{name}.{node.attr} (line {node.lineno})")
    return bad


def test_no_plant_internals_outside_sim() -> None:
    found = {}
    for path in PKG.rglob("*.py"):
        if "sim" in path.relative_to(PKG).parts[:1]:
            continue
        bad = _plant_accesses(ast.parse(path.read_text()))
        if bad:
            found[str(path.relative_to(PKG))] = bad
    assert not found, found


def test_the_check_finds_an_access() -> None:
    found = _plant_accesses(ast.parse("x = b.plant._tau + plant.pb.foo"))
    assert sorted(found) == ["plant._tau (line 1)", "plant.pb (line 1)"]


MAX_PARAMETERS = 16
"""No function in bipedrl takes more (group arguments into records / named tuples)."""


def _parameter_counts(tree: ast.AST) -> list[tuple[str, int, int]]:
    """(name, line, parameter count) of every function and lambda in ``tree`` (positional,
    keyword-only, *args and **kwargs each count; ``self`` too)."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            a = node.args
            n = (len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
                 + (a.vararg is not None) + (a.kwarg is not None))
            out.append((getattr(node, "name", "<lambda>"), node.lineno, n))
    return out


def test_no_function_takes_more_than_16_parameters() -> None:
    found = {}
    for path in PKG.rglob("*.py"):
        big = [f"{name} (line {line}): {n}" for name, line, n
               in _parameter_counts(ast.parse(path.read_text())) if n > MAX_PARAMETERS]
        if big:
            found[str(path.relative_to(PKG))] = big
    assert not found, found


def test_the_parameter_count_sees_every_kind() -> None:
    src = "def f(a, /, b, *c, d, **e): pass\nclass K:\n    def m(self, x=1): pass\n"
    assert sorted(_parameter_counts(ast.parse(src))) == [("f", 1, 5), ("m", 3, 2)]
