"""Templates and configuration: complete, typed, and clear about mistakes."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from dialogue.config import ConfigError, DialogueConfig
from dialogue.templates import DEFAULT_PATH, REQUIRED, TemplateError, Templates, spoken_list, with_article


def test_default_templates_have_the_paper_wording() -> None:
    t = Templates.load()
    assert t.render("did_you_say", label="laundry detergent") == "Did you say laundry detergent?"
    assert t.render("show_me", label="soda can") == "Ok, could you show me the soda can?"
    assert t.render("finished_learning", label="soda can") == "I finished learning the soda can."
    assert (
        t.render("ask_name_again") == "Ohh, I see... Could you say just the name of the object again please?"
    )
    assert t.render("recognised", label="shampoo") == "It's a shampoo."
    assert t.render("recognised_unsure", label="mug") == "I think it's a mug?"
    assert t.render("unknown_object") == "I don't know this object. What is it?"
    assert (
        t.render("component_down", component="nlu") == "My language understanding is not working right now."
    )


def test_missing_and_unknown_slots_are_errors(tmp_path: Path) -> None:
    data = yaml.safe_load(DEFAULT_PATH.read_text())
    del data["greet"]
    with pytest.raises(TemplateError, match="missing templates: greet"):
        Templates.from_mapping(data)
    data["greet"] = "Hi {user}"
    with pytest.raises(TemplateError, match="unknown slot"):
        Templates.from_mapping(data)
    with pytest.raises(TemplateError, match="cannot read"):
        Templates.load(tmp_path / "none.yml")


def test_own_templates_file(tmp_path: Path) -> None:
    data = yaml.safe_load(DEFAULT_PATH.read_text())
    data["goodbye"] = "See you, {label}!"
    path = tmp_path / "t.yml"
    path.write_text(yaml.safe_dump(data))
    t = Templates.load(path)
    assert t.render("goodbye") == "See you, {label}!"  # an unfilled slot shows, it does not crash
    assert t.texts.keys() >= REQUIRED


def test_articles_and_lists() -> None:
    assert with_article("apple") == "an apple" and with_article("mug") == "a mug" and with_article("") == "a "
    assert spoken_list([]) == "" and spoken_list(["a"]) == "a"
    assert spoken_list(["a", "b", "c"]) == "a, b and c"


def test_config_overrides_are_typed() -> None:
    config = DialogueConfig().replace({"answer_timeout_s": 5, "confirm_labels": False})
    assert config.answer_timeout_s == 5.0 and config.confirm_labels is False
    with pytest.raises(ConfigError, match="unknown dialogue setting"):
        DialogueConfig().replace({"answer_timeout": 5})
    with pytest.raises(ConfigError, match="must be of type bool"):
        DialogueConfig().replace({"confirm_labels": "yes"})
    with pytest.raises(ConfigError, match="min_learn_views"):
        DialogueConfig(min_learn_views=40)
    with pytest.raises(ConfigError, match="positive"):
        DialogueConfig(answer_timeout_s=0)
