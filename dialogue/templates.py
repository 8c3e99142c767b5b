"""Response templates: every sentence the robot says comes from one YAML file (dialogue/templates.yml).

Why a data file: wording is changed, translated or matched to a paper without touching the state machine,
and the loader checks at start-up that every sentence the manager needs exists with known slots only.
"""

from __future__ import annotations

import string
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

DEFAULT_PATH = Path(__file__).with_name("templates.yml")
SLOTS = frozenset({"label", "a_label", "known", "a_known", "labels", "count", "total", "component"})
REQUIRED = frozenset(
    {
        "recognised", "recognised_unsure", "unknown_object", "feedback_thanks", "what_is_it_then",
        "looking", "did_you_say", "ask_name_again", "ask_name", "name_attempts_exhausted",
        "same_as_known", "alias_merged", "alias_declined", "show_me", "finished_learning",
        "object_lost", "object_back", "learned_partially", "learning_abandoned", "still_learning",
        "no_object", "several_objects", "still_several", "object_gone",
        "views_timeout", "still_looking", "confirm_forget", "forgot", "kept", "forget_unknown",
        "forget_which", "known_labels", "known_nothing", "greet", "goodbye", "help", "cancelled",
        "nothing_to_cancel", "rephrase", "offer_help", "repeat", "not_now", "nothing_pending",
        "answer_please", "answer_timeout", "forget_timeout", "choose_timeout", "component_down",
        "component_back",
        "component_unavailable", "internal_error", "name_looks_wrong", "not_learned", "doubt_timeout",
        "known_item", "known_item_aliases", "confirm_forget_all", "forgot_all", "kept_all",
        "forget_all_timeout", "you_are_welcome",
    }
)  # fmt: skip


class TemplateError(ValueError):
    """The templates file is unreadable, incomplete or uses an unknown slot."""


@dataclass(frozen=True)
class Templates:
    texts: Mapping[str, str]
    component_names: Mapping[str, str]

    @classmethod
    def load(cls, path: str | Path | None = None) -> Templates:
        source = Path(path) if path is not None else DEFAULT_PATH
        try:
            data = yaml.safe_load(source.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise TemplateError(f"{source}: cannot read templates ({exc})") from None
        return cls.from_mapping(data, str(source))

    @classmethod
    def from_mapping(cls, data: Any, where: str = "templates") -> Templates:
        if not isinstance(data, dict):
            raise TemplateError(f"{where}: expected a mapping of template names to sentences")
        names = data.get("component_names", {})
        if not isinstance(names, dict) or not all(isinstance(v, str) for v in names.values()):
            raise TemplateError(f"{where}: component_names must map component ids to words")
        texts = {k: v for k, v in data.items() if k != "component_names"}
        missing = sorted(REQUIRED - texts.keys())
        if missing:
            raise TemplateError(f"{where}: missing templates: {', '.join(missing)}")
        for key, text in texts.items():
            if not isinstance(text, str):
                raise TemplateError(f"{where}: template {key!r} must be a string")
            slots = {name for _, name, _, _ in string.Formatter().parse(text) if name is not None}
            unknown = slots - SLOTS
            if unknown:
                raise TemplateError(f"{where}: template {key!r} uses unknown slot(s) {sorted(unknown)}")
        return cls(texts=texts, component_names={str(k): v for k, v in names.items()})

    def render(self, key: str, **slots: Any) -> str:
        """The sentence ``key`` with its slots filled; articles are derived from ``label``/``known``."""
        values = dict(slots)
        for name in ("label", "known"):
            if name in values:
                values[f"a_{name}"] = with_article(str(values[name]))
        if "component" in values:
            values["component"] = self.component_names.get(values["component"], values["component"])
        return self.texts[key].format_map(_Missing(values))


def with_article(label: str) -> str:
    """ "a mug", "an apple": by the first letter, which is right for the household labels used here."""
    article = "an" if label[:1].lower() in ("a", "e", "i", "o", "u") else "a"
    return f"{article} {label}"


def spoken_list(items: list[str]) -> str:
    """ "mug", "mug and bowl", "mug, bowl and apple"."""
    if len(items) <= 1:
        return "".join(items)
    return f"{', '.join(items[:-1])} and {items[-1]}"


class _Missing(dict[str, Any]):
    """Leaves an unfilled slot visible rather than raising mid-conversation."""

    def __missing__(self, key: str) -> str:
        return "{" + key + "}"
