"""The out-of-scope rule: below a calibrated confidence, an utterance is not forced into an intent.

Part et al. found no single confidence that separates known from unknown intents, so the threshold is
not guessed: it is chosen on cross-validated predictions of the training data (held-out folds, never
the test set), as the value that maximises accuracy once the rule is applied. The training data also
holds explicit out-of-scope examples, so the classifier can say "out_of_scope" itself; the threshold
catches what lies far from every class.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from nlu.result import OUT_OF_SCOPE, IntentScore

GRID = np.round(np.arange(0.0, 0.91, 0.01), 2)


def decide(ranking: Sequence[IntentScore], threshold: float) -> tuple[str, float]:
    """The intent and its confidence after the rule. Below the threshold the confidence reported is
    1 - top confidence: how sure the classifier is that the utterance is *not* its best guess."""
    if not ranking:
        return OUT_OF_SCOPE, 1.0
    top = ranking[0]
    if top.name == OUT_OF_SCOPE or top.confidence >= threshold:
        return top.name, top.confidence
    return OUT_OF_SCOPE, 1.0 - top.confidence


def calibrate(rankings: Sequence[Sequence[IntentScore]], gold: Sequence[str]) -> float:
    """The threshold on GRID with the best rule-applied accuracy (the middle one when several tie)."""
    if len(rankings) != len(gold) or not gold:
        raise ValueError("calibration needs one ranking per gold intent, and at least one")
    accuracy = np.array([_accuracy(rankings, gold, float(t)) for t in GRID])
    best = GRID[accuracy >= accuracy.max() - 1e-12]
    return float(best[len(best) // 2])


def _accuracy(rankings: Sequence[Sequence[IntentScore]], gold: Sequence[str], threshold: float) -> float:
    return float(np.mean([decide(r, threshold)[0] == g for r, g in zip(rankings, gold, strict=True)]))
