"""What every NLU backend answers: the intent, how sure it is, the full ranking and the entity."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

OUT_OF_SCOPE = "out_of_scope"
# The one list of intent names: dialogue keeps its own literal enum (libraries never import each other),
# and tests/test_vocabulary.py checks the two agree.
INTENTS = (
    "recognize",
    "request_learn",
    "confirm",
    "reject",
    "forget",
    "forget_all",
    "list_known",
    "greet",
    "goodbye",
    "cancel",
    "help",
    "thanks",
    OUT_OF_SCOPE,
)
# Intents whose utterances may name an object; every other intent reports ``entity=None``.
ENTITY_INTENTS = frozenset({"request_learn", "confirm", "reject", "forget"})


@dataclass(frozen=True)
class IntentScore:
    name: str
    confidence: float


@dataclass(frozen=True)
class ParseResult:
    """One parsed utterance. ``ranking`` is the classifier's, best first, before the out-of-scope rule."""

    text: str
    intent: str
    confidence: float
    ranking: tuple[IntentScore, ...] = field(default_factory=tuple)
    entity: str | None = None

    def to_dict(self, ranking: bool = True) -> dict[str, Any]:
        out: dict[str, Any] = {
            "text": self.text,
            "intent": self.intent,
            "confidence": round(self.confidence, 4),
            "entity": self.entity,
        }
        if ranking:
            out["ranking"] = [{"name": s.name, "confidence": round(s.confidence, 4)} for s in self.ranking]
        return out
