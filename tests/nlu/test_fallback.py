from __future__ import annotations

import pytest

from nlu import OUT_OF_SCOPE, IntentScore
from nlu.fallback import calibrate, decide


def _ranking(name: str, confidence: float) -> list[IntentScore]:
    return [IntentScore(name, confidence), IntentScore("other", 1.0 - confidence)]


def test_below_threshold_is_out_of_scope() -> None:
    assert decide(_ranking("greet", 0.9), 0.5) == ("greet", 0.9)
    intent, confidence = decide(_ranking("greet", 0.3), 0.5)
    assert intent == OUT_OF_SCOPE and confidence == pytest.approx(0.7)
    assert decide([], 0.5) == (OUT_OF_SCOPE, 1.0)


def test_calibration_separates_confident_in_scope_from_unsure_out_of_scope() -> None:
    rankings = [_ranking("greet", c) for c in (0.9, 0.8, 0.7)] + [
        _ranking("greet", c) for c in (0.2, 0.3, 0.4)
    ]
    gold = ["greet"] * 3 + [OUT_OF_SCOPE] * 3
    threshold = calibrate(rankings, gold)
    assert 0.4 < threshold <= 0.7
    assert [decide(r, threshold)[0] for r in rankings] == gold


def test_calibration_needs_matching_input() -> None:
    with pytest.raises(ValueError):
        calibrate([], [])
