"""``apprentice dialogue graph`` and ``apprentice dialogue check``."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from bridge.cli import main

CORPUS = Path(__file__).resolve().parents[2] / "corpora" / "dialogues"


def test_graph_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "dialogue.png"
    assert main(["dialogue", "graph", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_check_accepts_the_corpus(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["dialogue", "check", *map(str, sorted(CORPUS.glob("*.yml")))]) == 0
    assert "paper.yml: 2 dialogue(s) OK" in capsys.readouterr().out


def test_check_reports_bad_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yml"
    bad.write_text("name: x\nturns:\n  - usr: hello\n")
    assert main(["dialogue", "check", str(bad)]) == 1
    assert "unknown key(s) usr" in capsys.readouterr().err


def test_check_simulate_prints_the_summary(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["dialogue", "check", "--simulate", str(CORPUS / "paper.yml")]) == 0
    assert capsys.readouterr().out.rstrip().endswith("2 passed, 0 failed")


def test_graph_groups_arrows_and_has_a_legend(tmp_path: Path) -> None:
    from dialogue.graph import draw

    source = draw(tmp_path / "dialogue.dot").read_text(encoding="utf-8")
    arrows = re.findall(r'(\w+) -> (\w+) \[label=("[^"]*"|\S+) color="([^"]+)"', source)
    keys = [(a, b, colour) for a, b, _, colour in arrows]
    assert len(keys) == len(set(keys)), "one arrow per source, destination and kind"
    assert all(label.count("cancel") == 0 for *_, label, _ in arrows), "cancel is in the legend"
    assert sum(b == "back_to_idle" for _, b, _ in keys) >= 8
    assert "legend" in source and "cancel, goodbye" in source
