"""The interface every NLU backend implements, and the one place a ParseResult is composed.

A backend only *ranks* intents; normalising the text, the out-of-scope rule and entity extraction are
shared, so the Rasa and builtin backends differ in nothing but their classifier.
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Sequence
from types import TracebackType
from typing import Self

from spacy.tokens import Doc

from nlu import closing, entities, fallback, spacy_model
from nlu.corpus import Example
from nlu.labels import canonical_label
from nlu.result import ENTITY_INTENTS, OUT_OF_SCOPE, IntentScore, ParseResult
from nlu.text import has_words, normalise

log = logging.getLogger(__name__)


class NLUError(RuntimeError):
    """A backend that cannot answer (its server died and could not be restarted, training failed)."""


class NLUBackend(ABC):
    """``parse(text) -> ParseResult`` over a trained intent classifier. Use as a context manager."""

    name: str = "abstract"

    def __init__(self, threshold: float, spacy_name: str = spacy_model.DEFAULT_MODEL) -> None:
        self.threshold = threshold
        self.spacy_name = spacy_name

    @abstractmethod
    def rank(self, texts: Sequence[str], docs: Sequence[Doc]) -> list[list[IntentScore]]:
        """Intent rankings (best first, confidences summing to ~1) for normalised texts and their parses."""

    @abstractmethod
    def cross_validate(self, examples: Sequence[Example], folds: int) -> list[list[IntentScore]]:
        """Rankings of every example by a model trained on the other folds (stratified by intent)."""

    @abstractmethod
    def close(self) -> None:
        """Release what the backend holds (a server process); parse() must not be called afterwards."""

    def parse(self, text: str) -> ParseResult:
        """The intent and entity of one utterance. Any string is valid input."""
        return self.parse_many([text])[0]

    def parse_many(self, texts: Sequence[str]) -> list[ParseResult]:
        clean = [normalise(t) for t in texts]
        wordy = [i for i, t in enumerate(clean) if has_words(t)]
        docs = spacy_model.analyse_many([clean[i] for i in wordy], self.spacy_name)
        rankings = self.rank([clean[i] for i in wordy], docs) if wordy else []
        results = [ParseResult(text=t, intent=OUT_OF_SCOPE, confidence=1.0) for t in clean]
        for i, doc, ranking in zip(wordy, docs, rankings, strict=True):
            results[i] = compose(clean[i], doc, ranking, self.threshold)
        return results

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def compose(text: str, doc: Doc, ranking: Sequence[IntentScore], threshold: float) -> ParseResult:
    """Apply the out-of-scope rule and the closing rule and, for intents that name objects, extract
    the entity."""
    intent, confidence = fallback.decide(ranking, threshold)
    intent, confidence = closing.close(doc, intent, confidence, ranking)
    entity = canonical_label(entities.extract(doc)) if intent in ENTITY_INTENTS else None
    return ParseResult(text=text, intent=intent, confidence=confidence, ranking=tuple(ranking), entity=entity)
