"""`apprentice nlu parse|test` and `apprentice bench nlu`, driven through their own argparse wiring."""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import pytest

from bridge.benchmarks import nlu as bench
from bridge.commands import nlu as command
from nlu.builtin import BuiltinBackend


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    command.register(parser.add_subparsers(dest="verb"))
    args = parser.parse_args(argv)
    return int(args.func(args))


@pytest.fixture
def trained(monkeypatch: pytest.MonkeyPatch, builtin: BuiltinBackend) -> None:
    """Reuse the session's trained backend instead of training one per command (closing is a no-op)."""
    monkeypatch.setattr(command, "_backend", lambda args: builtin)


@pytest.mark.usefixtures("trained")
def test_parse_writes_one_json_object_per_stdin_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr("sys.stdin", io.StringIO("This is a box of cookies\n\nwhat is this\n"))
    assert _run(["nlu", "parse", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [(d["intent"], d["entity"]) for d in lines] == [
        ("request_learn", "box of cookies"),
        ("out_of_scope", None),
        ("recognize", None),
    ]
    assert set(lines[0]) == {"text", "intent", "confidence", "entity"}


@pytest.mark.usefixtures("trained")
def test_test_reports_accuracy_confusion_and_entities(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    held_out = tmp_path / "mini.yml"
    held_out.write_text(
        'version: "3.1"\nnlu:\n- intent: request_learn\n  examples: |\n    - this is a [soda can](object)\n'
        "- intent: greet\n  examples: |\n    - hello robot\n"
    )
    assert _run(["nlu", "test", str(held_out), "--folds", "0", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)["test"]
    assert report["examples"] == 2 and report["accuracy"] == 1.0 and report["entity_exact_match"] == 1.0
    assert report["labels"] == ["request_learn", "greet"] and report["confusion"] == [[1, 0], [0, 1]]


def test_test_rejects_a_file_that_is_not_nlu_data(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yml"
    bad.write_text("just: a mapping\n")
    assert _run(["nlu", "test", str(bad)]) == 2
    assert "Rasa NLU format" in capsys.readouterr().err


def test_measure_reports_percentiles() -> None:
    figures = bench.measure(lambda text: text.upper(), ["a", "b", "c"], passes=2)
    assert figures["n"] == 6
    assert 0.0 <= figures["p50_ms"] <= figures["p95_ms"] <= figures["max_ms"]


def test_bench_reports_an_unavailable_backend_with_its_reason(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("APPRENTICE_RASA", str(tmp_path / "absent" / "rasa"))
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    result = bench.run(parser.parse_args(["--backends", "rasa", "--state-dir", str(tmp_path)]))
    assert "no Rasa executable" in result["in_process"]["rasa"]["unavailable"]
    assert result["over_zenoh"] == {}
