"""Scoring a backend: intent accuracy, per-intent precision/recall/F1, confusion matrix, entity exact-match.

Scores are end to end: the entity counts as right only if the whole ParseResult carries it, so an
intent error that hides an entity is an entity error too. Entities are scored on the examples whose
gold intent names objects (ENTITY_INTENTS); an unmarked one there must yield no entity.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

from sklearn.metrics import confusion_matrix, precision_recall_fscore_support

from nlu import spacy_model
from nlu.backend import NLUBackend, compose
from nlu.corpus import Example
from nlu.result import ENTITY_INTENTS, INTENTS, ParseResult
from nlu.text import normalise


@dataclass(frozen=True)
class IntentScores:
    precision: float
    recall: float
    f1: float
    support: int


@dataclass(frozen=True)
class Report:
    examples: int
    accuracy: float
    entity_examples: int
    entity_exact_match: float
    per_intent: dict[str, IntentScores]
    labels: list[str]
    confusion: list[list[int]]  # rows: gold intent, columns: predicted intent, both in ``labels`` order
    errors: list[dict[str, Any]]

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def evaluate(results: Sequence[ParseResult], examples: Sequence[Example]) -> Report:
    if len(results) != len(examples) or not examples:
        raise ValueError("need one result per example, and at least one example")
    gold = [ex.intent for ex in examples]
    predicted = [r.intent for r in results]
    labels = [i for i in INTENTS if i in gold or i in predicted] + sorted(
        set(gold + predicted) - set(INTENTS)
    )
    precision, recall, f1, support = precision_recall_fscore_support(
        gold, predicted, labels=labels, zero_division=0
    )
    entity_pairs = [
        (r.entity, ex.entity) for r, ex in zip(results, examples, strict=True) if ex.intent in ENTITY_INTENTS
    ]
    errors = [
        {"text": ex.text, "intent": ex.intent, "predicted": r.intent, "entity": ex.entity, "got": r.entity}
        for r, ex in zip(results, examples, strict=True)
        if r.intent != ex.intent or (ex.intent in ENTITY_INTENTS and r.entity != ex.entity)
    ]
    return Report(
        examples=len(examples),
        accuracy=sum(p == g for p, g in zip(predicted, gold, strict=True)) / len(gold),
        entity_examples=len(entity_pairs),
        entity_exact_match=sum(p == g for p, g in entity_pairs) / len(entity_pairs) if entity_pairs else 1.0,
        per_intent={
            label: IntentScores(float(precision[i]), float(recall[i]), float(f1[i]), int(support[i]))
            for i, label in enumerate(labels)
        },
        labels=labels,
        confusion=confusion_matrix(gold, predicted, labels=labels).tolist(),
        errors=errors,
    )


def score_backend(backend: NLUBackend, examples: Sequence[Example]) -> Report:
    """Score ``backend`` as trained on held-out ``examples``."""
    return evaluate(backend.parse_many([ex.text for ex in examples]), examples)


def cross_validation(backend: NLUBackend, examples: Sequence[Example], folds: int) -> Report:
    """Score models of ``backend``'s kind trained on k-1 folds of ``examples`` on the remaining fold.

    The out-of-scope threshold applied is the backend's own, calibrated on (the same) training data:
    a slightly optimistic figure for the out-of-scope class, said so in docs/NLU.md."""
    rankings = backend.cross_validate(examples, folds)
    texts = [normalise(ex.text) for ex in examples]
    docs = spacy_model.analyse_many(texts, backend.spacy_name)
    results = [
        compose(text, doc, ranking, backend.threshold)
        for text, doc, ranking in zip(texts, docs, rankings, strict=True)
    ]
    return evaluate(results, examples)
