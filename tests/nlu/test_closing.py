"""The closing rule: a farewell ends the conversation even when the classifier heard politeness."""

from __future__ import annotations

import pytest

from nlu import spacy_model
from nlu.backend import compose
from nlu.closing import is_farewell
from nlu.result import IntentScore


def _ranking(top: str, second: str = "goodbye") -> list[IntentScore]:
    return [IntentScore(top, 0.49), IntentScore(second, 0.3), IntentScore("greet", 0.21)]


@pytest.mark.parametrize(
    "text",
    ["thanks, bye", "thank you, goodbye", "cheers bye bye", "ta, see you", "thanks good night", "take care"],
)
def test_a_farewell_among_thanks_is_goodbye(text: str) -> None:
    doc = spacy_model.analyse_many([text])[0]
    assert is_farewell(doc)
    result = compose(text, doc, _ranking("thanks"), threshold=0.2)
    assert (result.intent, result.entity) == ("goodbye", None)
    assert result.confidence == pytest.approx(0.49)


@pytest.mark.parametrize("text", ["thank you", "thanks a lot robot", "yes", "hello there", "a goblet"])
def test_no_farewell_leaves_the_intent(text: str) -> None:
    doc = spacy_model.analyse_many([text])[0]
    assert not is_farewell(doc)
    assert compose(text, doc, _ranking("thanks"), threshold=0.2).intent == "thanks"


def test_a_request_with_a_farewell_stays_a_request() -> None:
    text = "forget the mug, bye"
    doc = spacy_model.analyse_many([text])[0]
    result = compose(text, doc, _ranking("forget"), threshold=0.2)
    assert (result.intent, result.entity) == ("forget", "mug")
