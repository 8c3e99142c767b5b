"""The scripted-dialogue format: what loads, and the errors for what does not."""

from __future__ import annotations

from pathlib import Path

import pytest

from dialogue.ports import Intent
from dialogue.script import CameraSource, ScriptError, load_scripts, parse_scripts

ISSUE_EXAMPLE = """
name: wrong recognition is corrected
settings: {open_set: false}
knowledge: [shampoo]
camera: synthetic:laundry_detergent
turns:
  - user: What is this?
    robot: It's a shampoo.
  - user: No, it's laundry detergent.
    robot: Did you say laundry detergent?
  - user: "Yes."
    robot: Ok, could you show me the laundry detergent?
  - robot: I finished learning the laundry detergent.
  - show: synthetic:mug
  - user: This is a soda can.
    nlu: {intent: request_learn, entity: soda}
    robot: Did you say soda?
expect:
  knowledge: [shampoo, laundry detergent]
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "d.yml"
    path.write_text(text, encoding="utf-8")
    return path


def test_the_issue_example_loads(tmp_path: Path) -> None:
    (script,) = load_scripts(write(tmp_path, ISSUE_EXAMPLE))
    assert script.name == "wrong recognition is corrected"
    assert script.world_settings == {"open_set": False} and script.dialogue_settings == {}
    assert script.camera == CameraSource("synthetic", "laundry_detergent")
    assert [k.label for k in script.knowledge] == ["shampoo"]
    assert script.turns[3].continues and not script.turns[4].continues
    assert script.turns[4].show == CameraSource("synthetic", "mug")
    nlu = script.turns[5].nlu
    assert nlu is not None and nlu.intent == Intent.REQUEST_LEARN and nlu.entity == "soda"
    assert script.expect_knowledge == ("laundry detergent", "shampoo")


def test_dialogue_lists_and_regex_lines() -> None:
    scripts = parse_scripts(
        {
            "dialogues": [
                {"name": "a", "turns": [{"user": "hi", "robot": "/Hel+o.*/"}]},
                {"name": "b", "turns": [{"user": "x", "robot": ["one  two", "three"]}]},
            ]
        }
    )
    assert [s.name for s in scripts] == ["a", "b"]
    assert scripts[0].turns[0].robot[0].matches("Hello there")
    assert not scripts[0].turns[0].robot[0].matches("Help")
    assert scripts[1].turns[0].robot[0].matches(" one two ")


@pytest.mark.parametrize(
    ("source", "parsed"),
    [
        ("synthetic:box of cookies/2@3", CameraSource("synthetic", "box_of_cookies", 2, 3)),
        ("synthetic:mug@4", CameraSource("synthetic", "mug", 1, 4)),
        ("synthetic:empty", CameraSource("synthetic", "empty")),
        ("pcd:../shared/data/pcl/x.pcd", CameraSource("pcd", path="../shared/data/pcl/x.pcd")),
        ("replay:session.mcap", CameraSource("replay", path="session.mcap")),
    ],
)
def test_camera_sources(source: str, parsed: CameraSource) -> None:
    assert CameraSource.parse(source, "here") == parsed


def test_knowledge_from_a_named_showing() -> None:
    (script,) = parse_scripts(
        {"name": "k", "knowledge": [{"label": "mug", "from": "synthetic:mug/2@3"}], "turns": [{"user": "hi"}]}
    )
    assert script.knowledge[0].source == CameraSource("synthetic", "mug", 2, 3)


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"turns": [{"user": "x"}]}, "'name' must be a non-empty string"),
        ({"name": "n"}, "'turns' must be a non-empty list"),
        ({"name": "n", "turns": [{"usr": "x"}]}, "turns[0]: unknown key(s) usr"),
        ({"name": "n", "turns": [{"user": True}]}, "quote"),
        ({"name": "n", "turns": [{"robot": "/(/"}]}, "bad regular expression"),
        ({"name": "n", "camera": "webcam:0", "turns": [{"user": "x"}]}, "unknown camera kind"),
        ({"name": "n", "camera": "synthetic:mug/0", "turns": [{"user": "x"}]}, "start at 1"),
        ({"name": "n", "turns": [{"user": "x", "nlu": {"intent": "dance"}}]}, "unknown intent 'dance'"),
        ({"name": "n", "turns": [{"nlu": {"intent": "greet"}}]}, "need a 'user' line"),
        ({"name": "n", "turns": [{"wait": -1}]}, "'wait' must be"),
        ({"name": "n", "turns": [{"user": "x", "confidence": 2}]}, "within [0, 1]"),
        (
            {"name": "n", "settings": {"answer_timeout_s": "soon"}, "turns": [{"user": "x"}]},
            "must be of type",
        ),
        ({"name": "n", "settings": {"learn_views": 0}, "turns": [{"user": "x"}]}, "at least 1"),
        ({"name": "n", "turns": [{"user": "x"}], "expect": {"state": "dancing"}}, "unknown state"),
        ({"name": "n", "turns": [{"user": "x"}], "expect": {"knowledge": "mug"}}, "list of labels"),
        ({"dialogues": []}, "non-empty list"),
        ({"dialogues": [{"name": "a", "turns": [{"user": "x"}]}] * 2}, "duplicate dialogue names: a"),
        ([1, 2], "must be a mapping"),
    ],
)
def test_errors_say_where_and_what(data: object, message: str) -> None:
    with pytest.raises(ScriptError) as error:
        parse_scripts(data, "file.yml")
    assert message in str(error.value) and str(error.value).startswith("file.yml")


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(ScriptError, match="cannot read"):
        load_scripts(tmp_path / "missing.yml")
    with pytest.raises(ScriptError, match="not valid YAML"):
        load_scripts(write(tmp_path, "name: [unclosed"))
