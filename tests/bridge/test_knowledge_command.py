"""``apprentice knowledge``: import is idempotent and every message says what changed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bridge.cli import main
from gwr.memory import PerceptualMemory

DIM = 16


def _showing(seed: int, episode: int, n: int = 20) -> np.ndarray:
    center = np.random.default_rng(seed).normal(size=DIM) * 3
    return center + 0.3 * np.random.default_rng(1000 * seed + episode).normal(size=(n, DIM))


def _fill(path: Path, labels: list[str]) -> None:
    with PerceptualMemory(path, backbone="resnet18-test", dim=DIM) as memory:
        for seed, label in enumerate(labels):
            memory.learn(label, _showing(seed, 0))
            memory.learn(label, _showing(seed, 1))


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    assert main(["knowledge", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _views(capsys: pytest.CaptureFixture[str], memory: Path) -> dict[str, int]:
    listing = _run(capsys, "list", "--memory", str(memory))
    return {item["label"]: item["views"] for item in listing["labels"]}


def test_importing_an_export_twice_adds_its_showings_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source, target, export = tmp_path / "a.sqlite", tmp_path / "b.sqlite", tmp_path / "k.npz"
    _fill(source, ["mug", "banana"])
    _run(capsys, "export", str(export), "--memory", str(source))
    first = _run(capsys, "import", str(export), "--memory", str(target))
    assert sorted(first["new"]) == ["banana", "mug"] and first["skipped"] == []
    once = _views(capsys, target)
    second = _run(capsys, "import", str(export), "--memory", str(target))
    assert second["imported"] == [] and sorted(second["skipped"]) == ["banana", "mug"]
    assert _views(capsys, target) == once == {"mug": 40, "banana": 40}
    # Into the memory it was exported from: nothing new either.
    assert _run(capsys, "import", str(export), "--memory", str(source))["imported"] == []


def test_a_changed_export_is_imported_whole(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A class is one network: an export whose mug learned one more showing is a new network, and it
    is absorbed whole (its two older showings as well); only identical networks are recognised."""
    source, target, export = tmp_path / "a.sqlite", tmp_path / "b.sqlite", tmp_path / "k.npz"
    _fill(source, ["mug"])
    _run(capsys, "export", str(export), "--memory", str(source))
    _run(capsys, "import", str(export), "--memory", str(target))
    with PerceptualMemory(source, backbone="resnet18-test", dim=DIM) as memory:
        memory.learn("mug", _showing(0, 2))  # a third showing: the export now differs
    _run(capsys, "export", str(export), "--memory", str(source))
    result = _run(capsys, "import", str(export), "--memory", str(target))
    assert result["imported"] == ["mug"] and result["views_added"] == {"mug": 60}


def test_merge_says_what_was_merged(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    memory = tmp_path / "m.sqlite"
    _fill(memory, ["mug", "cup"])
    assert main(["knowledge", "merge", "cup", "mug", "--memory", str(memory)]) == 0
    out = capsys.readouterr().out.strip()
    assert out.startswith("merged 'cup' into 'mug': 40 views from 2 showing(s) moved;"), out
    assert "'mug' now has 80 views from 4 showing(s), also named cup" in out


def test_the_default_memory_is_in_the_state_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("APPRENTICE_STATE_DIR", str(tmp_path / "state"))
    monkeypatch.chdir(tmp_path)  # not .state/ under the working directory
    _fill(tmp_path / "state" / "memory.sqlite", ["mug"])
    listing = _run(capsys, "list")
    assert listing["memory"] == str(tmp_path / "state" / "memory.sqlite")
    assert [item["label"] for item in listing["labels"]] == ["mug"]
