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
