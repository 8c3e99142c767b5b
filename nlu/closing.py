"""The closing rule: an utterance that ends the conversation is ``goodbye``, however polite.

"thanks, bye" and "great, see you" carry two speech acts, and a classifier trained on single
intents picks one of them: often ``thanks`` (or ``greet``, ``confirm``), which leaves the
conversation open although the user has said farewell. A farewell outweighs the politeness around
it, so when the classifier's intent is one of the small-talk intents below and the utterance holds
a farewell word or phrase, the intent is ``goodbye``. Intents that ask the robot to do something
("forget the mug, bye") are never turned into a farewell: the request is answered first.
"""

from __future__ import annotations

from collections.abc import Sequence

from spacy.tokens import Doc

from nlu.result import OUT_OF_SCOPE, IntentScore

GOODBYE = "goodbye"
# Intents a farewell overrides: politeness and answers, not requests.
CLOSABLE = frozenset({"thanks", "greet", "confirm", OUT_OF_SCOPE})
FAREWELL_WORDS = frozenset({"bye", "goodbye", "byebye", "farewell", "goodnight", "cya"})
FAREWELL_PHRASES = (
    ("good", "bye"),
    ("good", "night"),
    ("see", "you"),
    ("see", "ya"),
    ("take", "care"),
    ("talk", "to", "you", "later"),
    ("catch", "you", "later"),
)


def is_farewell(doc: Doc) -> bool:
    """Whether the utterance holds a farewell word or phrase."""
    words = [t.lower_ for t in doc if not t.is_punct and not t.is_space]
    if any(w in FAREWELL_WORDS for w in words):
        return True
    return any(
        tuple(words[i : i + len(phrase)]) == phrase
        for phrase in FAREWELL_PHRASES
        for i in range(len(words) - len(phrase) + 1)
    )


def close(doc: Doc, intent: str, confidence: float, ranking: Sequence[IntentScore]) -> tuple[str, float]:
    """``goodbye`` for a farewell the classifier called small talk; otherwise the intent unchanged.
    The confidence stays the decision's, or the classifier's goodbye score when that is higher."""
    if intent not in CLOSABLE or not is_farewell(doc):
        return intent, confidence
    score = max((s.confidence for s in ranking if s.name == GOODBYE), default=0.0)
    return GOODBYE, max(confidence, score)
