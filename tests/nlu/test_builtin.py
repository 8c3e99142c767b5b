from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nlu import INTENTS, OUT_OF_SCOPE, ParseResult, corpus
from nlu.builtin import BuiltinBackend
from nlu.evaluation import score_backend


def test_quality_on_the_held_out_test_set(builtin: BuiltinBackend) -> None:
    report = score_backend(builtin, corpus.load(corpus.TEST_FILE))
    assert report.accuracy >= 0.95, report.errors
    assert report.entity_exact_match >= 0.95, report.errors


@pytest.mark.parametrize(
    ("text", "intent", "entity"),
    [
        ("What is this?", "recognize", None),
        ("wat is this", "recognize", None),
        ("This is a box of cookies", "request_learn", "box of cookies"),
        ("No, it's laundry detergent", "reject", "laundry detergent"),
        ("yes", "confirm", None),
        ("forget the stapler", "forget", "stapler"),
        ("what objects do you know", "list_known", None),
        ("hello robot", "greet", None),
        ("bye", "goodbye", None),
        ("never mind", "cancel", None),
        ("what can you do", "help", None),
        ("what is the capital of spain", OUT_OF_SCOPE, None),
        ("thanks a lot", "thanks", None),
        ("forget everything you know", "forget_all", None),
        ("no, I said toaster", "reject", "toaster"),
        ("it is an orange", "request_learn", "orange"),
        ("can you tell me what I'm holding", "recognize", None),
    ],
)
def test_parse(builtin: BuiltinBackend, text: str, intent: str, entity: str | None) -> None:
    result = builtin.parse(text)
    assert (result.intent, result.entity) == (intent, entity)
    assert result.ranking and result.ranking[0].confidence >= result.ranking[-1].confidence


def test_threshold_is_calibrated_not_zero(builtin: BuiltinBackend) -> None:
    assert 0.0 < builtin.threshold < 0.9


def _valid(result: ParseResult) -> None:
    assert result.intent in INTENTS
    assert 0.0 <= result.confidence <= 1.0
    assert result.entity is None or (result.entity and result.entity == result.entity.lower().strip())


@pytest.mark.parametrize(
    "text", ["", "   ", "?!...", "😀😀😀", "\x00\x07\x1b[31m", "Ça, c'est une tasse", "x" * 10240]
)
def test_bad_input_gives_a_valid_result(builtin: BuiltinBackend, text: str) -> None:
    result = builtin.parse(text)
    _valid(result)
    if not any(c.isalnum() for c in text):
        assert result.intent == OUT_OF_SCOPE


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.text(max_size=300))
def test_any_text_gives_a_valid_result(builtin: BuiltinBackend, text: str) -> None:
    _valid(builtin.parse(text))


def test_cross_validation_gives_one_held_out_ranking_per_example(builtin: BuiltinBackend) -> None:
    examples = corpus.load(corpus.TRAIN_FILE)[::2]
    rankings = builtin.cross_validate(examples, folds=3)
    assert len(rankings) == len(examples) and all(rankings)
    accuracy = sum(r[0].name == ex.intent for r, ex in zip(rankings, examples, strict=True)) / len(examples)
    assert accuracy > 0.6
