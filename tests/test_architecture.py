"""The one rule: dialogue, nlu, vision and gwr never import zenoh, bridge or each other."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
LIBRARIES = ("dialogue", "nlu", "vision", "gwr")
FORBIDDEN_FOR_LIBRARIES = {"zenoh", "bridge", *LIBRARIES}


def imported_top_levels(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("library", LIBRARIES)
def test_library_imports_no_zenoh_and_no_sibling(library: str) -> None:
    offenders = {}
    for path in sorted((REPO / library).rglob("*.py")):
        bad = imported_top_levels(path) & (FORBIDDEN_FOR_LIBRARIES - {library})
        if bad:
            offenders[str(path.relative_to(REPO))] = sorted(bad)
    assert not offenders, f"architecture rule broken: {offenders}"


def test_bridge_is_where_zenoh_lives() -> None:
    assert any("zenoh" in imported_top_levels(p) for p in (REPO / "bridge").rglob("*.py"))


def test_every_package_is_importable() -> None:
    import importlib

    for package in (*LIBRARIES, "bridge"):
        assert importlib.import_module(package).__doc__, f"{package} needs a docstring saying what it is"
