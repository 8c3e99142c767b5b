"""The checker: transcripts compared line by line, failures shown, the closing summary line."""

from __future__ import annotations

from dialogue.checker import format_report, format_summary, run_script, run_scripts
from dialogue.script import Script, parse_scripts
from dialogue.simulated import SimulatedWorld, simulated_world


def one(data: dict[str, object]) -> Script:
    return parse_scripts(data, "t.yml")[0]


def test_a_passing_and_a_failing_dialogue() -> None:
    good = one({"name": "good", "turns": [{"user": "Hello", "robot": "/Hello!.*/"}]})
    bad = one(
        {
            "name": "bad",
            "knowledge": ["mug"],
            "camera": "synthetic:mug",
            "turns": [{"user": "What is this?", "robot": "It's a cup."}],
            "expect": {"knowledge": ["mug", "cup"]},
        }
    )
    results = run_scripts([good, bad], simulated_world)
    assert [r.passed for r in results] == [True, False]
    assert format_summary(results) == "1 passed, 1 failed"
    report = format_report(results)
    assert "t.yml::bad FAILED" in report
    assert 'expected "It\'s a cup."' in report and 'actual   "It\'s a mug."' in report
    assert "knowledge: expected ['cup', 'mug'], got ['mug']" in report
    assert report.endswith("1 passed, 1 failed")


def test_extra_and_missing_robot_lines_fail() -> None:
    extra = one({"name": "extra", "turns": [{"user": "Hello"}]})
    missing = one(
        {"name": "missing", "turns": [{"user": "Cancel.", "robot": ["There is nothing to cancel.", "Bye"]}]}
    )
    for script in (extra, missing):
        result = run_script(script, simulated_world)
        assert not result.passed
        assert any(line.expected is None or line.actual is None for line in result.lines)


def test_wait_fires_timeouts_and_state_is_checked() -> None:
    script = one(
        {
            "name": "wait",
            "turns": [
                {"user": "This is a bowl.", "robot": "Did you say bowl?"},
                {"wait": 5},
                {"wait": 16, "robot": "I didn't get an answer, so let's leave it for now."},
            ],
            "expect": {"state": "idle", "knowledge": []},
        }
    )
    assert run_script(script, simulated_world).passed


def test_a_world_that_cannot_start_fails_only_its_dialogue() -> None:
    script = one({"name": "w", "settings": {"gpu": True}, "turns": [{"user": "hi"}]})
    result = run_script(script, simulated_world)
    assert not result.passed and "could not set up" in result.problems[0]


def test_a_crashing_world_is_reported() -> None:
    class Broken(SimulatedWorld):
        def show(self, camera: object) -> None:
            raise RuntimeError("camera unplugged")

    script = one({"name": "c", "turns": [{"show": "synthetic:mug"}]})
    result = run_script(script, Broken)
    assert not result.passed and "camera unplugged" in result.problems[0]
