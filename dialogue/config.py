"""The dialogue manager's configuration: every threshold and time-out is a named, typed value."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


class ConfigError(ValueError):
    """A configuration value is missing, unknown or of the wrong type."""


@dataclass(frozen=True)
class DialogueConfig:
    """Defaults follow the paper (30 views to learn) or were chosen and documented in docs/DIALOGUE.md."""

    learn_views: int = 30  # accepted views collected to learn an object (paper, Sec. IV-B)
    recognise_views: int = 5  # views fused for one recognition
    min_learn_views: int = 10  # after a loss or time-out, learn anyway from at least this many views
    views_timeout_s: float = 30.0  # waiting for views (recognising / learning)
    reappear_timeout_s: float = 15.0  # waiting for a lost object to come back during learning
    answer_timeout_s: float = 20.0  # waiting for the user to answer a spoken question
    typed_answer_timeout_s: float | None = None  # after typed input (chat: typing is slower); None: the same
    confident_recognition: float = 0.6  # below this a recognition is phrased as a question
    doubt_recognition: float = 0.6  # taught a name, the object recognised this surely as another: ask
    asr_min_confidence: float = 0.5  # below this a spoken utterance is asked again
    alias_similarity: float = 0.7  # label similarity from which "is a cup the same as the mug?" is asked
    confirm_labels: bool = True  # ask "Did you say X?" before learning (the paper always does)
    max_misunderstandings: int = 2  # out-of-scope inputs in a row before help is offered
    max_name_attempts: int = 3  # rejected or missing names in a row before the robot gives up
    bare_name_confidence: float = 0.5  # asked for a name, a bare noun phrase beats an intent less sure
    templates: str | None = None  # path of a templates YAML file; None = dialogue/templates.yml

    def __post_init__(self) -> None:
        for name in ("learn_views", "recognise_views", "max_misunderstandings", "max_name_attempts"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be at least 1")
        if not 0 <= self.min_learn_views <= self.learn_views:
            raise ConfigError("min_learn_views must be within [0, learn_views]")
        for name in ("views_timeout_s", "reappear_timeout_s", "answer_timeout_s", "typed_answer_timeout_s"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ConfigError(f"{name} must be positive")

    def answer_timeout(self, source: str) -> float:
        """How long a question waits for an answer after input from ``source`` ("typed" or "asr")."""
        if source == "typed" and self.typed_answer_timeout_s is not None:
            return self.typed_answer_timeout_s
        return self.answer_timeout_s

    @classmethod
    def field_names(cls) -> frozenset[str]:
        return frozenset(f.name for f in dataclasses.fields(cls))

    def replace(self, overrides: Mapping[str, Any]) -> DialogueConfig:
        """A copy with ``overrides`` applied, type-checked (ints accepted for floats, nothing else)."""
        types = {f.name: f.type for f in dataclasses.fields(self)}
        checked: dict[str, Any] = {}
        for name, value in overrides.items():
            if name not in types:
                raise ConfigError(f"unknown dialogue setting {name!r} (known: {', '.join(sorted(types))})")
            checked[name] = _coerce(name, str(types[name]), value)
        return dataclasses.replace(self, **checked)


def _coerce(name: str, type_name: str, value: Any) -> Any:
    if type_name.endswith(" | None"):
        return None if value is None else _coerce(name, type_name.removesuffix(" | None"), value)
    if type_name == "bool":
        if isinstance(value, bool):
            return value
    elif type_name == "int":
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif type_name == "float":
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
    elif isinstance(value, str) or value is None:
        return value
    raise ConfigError(f"setting {name!r} must be of type {type_name}, got {value!r}")
