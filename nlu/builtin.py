"""The builtin backend: the paper's spaCy + SVM pipeline (Rasa's old spacy-sklearn), in process.

spaCy supplies lemmas (so "learned"/"learnt"/"learn" share a feature); the small model has no word
vectors, so character n-grams stand in for them and absorb speech-recognition slips ("wat", "lern").
A LinearSVC wrapped in CalibratedClassifierCV gives probabilities for the ranking; training on the
~350 examples takes a few seconds, so the model is trained at start-up rather than cached.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
from scipy import sparse
from sklearn.calibration import CalibratedClassifierCV
from sklearn.feature_extraction.text import TfidfVectorizer
from sklearn.model_selection import StratifiedKFold
from sklearn.svm import LinearSVC
from spacy.tokens import Doc

from nlu import fallback, spacy_model
from nlu.backend import NLUBackend
from nlu.config import BuiltinConfig
from nlu.corpus import Example
from nlu.result import IntentScore
from nlu.text import normalise

log = logging.getLogger(__name__)

Features = tuple[str, str]  # (lower-cased text, space-joined lemmas)


def features(text: str, doc: Doc) -> Features:
    return text.lower(), " ".join(t.lemma_.lower() for t in doc if not t.is_space)


class IntentModel:
    """Lemma (1-2 gram) and character (1-4 gram) tf-idf side by side, into a calibrated LinearSVC.

    Plain attributes rather than an sklearn Pipeline/FeatureUnion: their per-call validation cost
    several milliseconds per single-utterance parse, more than the classifier itself. The calibrator
    is fitted once on cross-validated decisions (``ensemble=False``), so one SVM answers each parse.
    """

    def __init__(self, config: BuiltinConfig) -> None:
        self.words = TfidfVectorizer(ngram_range=(1, 2), sublinear_tf=True, token_pattern=r"[^ ]+")
        self.chars = TfidfVectorizer(analyzer="char_wb", ngram_range=(1, 4), sublinear_tf=True)
        svm = LinearSVC(C=config.c, class_weight="balanced", random_state=config.seed)
        self.classifier = CalibratedClassifierCV(
            svm, cv=config.calibration_folds, method="sigmoid", ensemble=False
        )

    def fit(self, items: Sequence[Features], intents: Sequence[str]) -> IntentModel:
        self.words.fit([lemmas for _, lemmas in items])
        self.chars.fit([text for text, _ in items])
        self.classifier.fit(self._matrix(items), list(intents))
        return self

    def rankings(self, items: Sequence[Features]) -> list[list[IntentScore]]:
        probabilities = self.classifier.predict_proba(self._matrix(items))
        classes = [str(c) for c in self.classifier.classes_]
        return [
            [IntentScore(classes[j], float(row[j])) for j in np.argsort(-row, kind="stable")]
            for row in probabilities
        ]

    def _matrix(self, items: Sequence[Features]) -> sparse.csr_matrix:
        words = self.words.transform([lemmas for _, lemmas in items])
        chars = self.chars.transform([text for text, _ in items])
        return sparse.hstack([words, chars], format="csr")


class BuiltinBackend(NLUBackend):
    name = "builtin"

    def __init__(
        self,
        examples: Sequence[Example],
        config: BuiltinConfig | None = None,
        threshold: float | None = None,
        spacy_name: str = spacy_model.DEFAULT_MODEL,
    ) -> None:
        """Train on ``examples``; ``threshold`` None calibrates it on cross-validation (docs/NLU.md)."""
        super().__init__(threshold=0.0, spacy_name=spacy_name)
        self.config = config or BuiltinConfig()
        items = self._featurise(examples)
        self.model = IntentModel(self.config).fit(items, [ex.intent for ex in examples])
        if threshold is None:
            held_out = self._cross_validate(items, examples, self.config.threshold_folds)
            threshold = fallback.calibrate(held_out, [ex.intent for ex in examples])
        self.threshold = threshold
        log.info("builtin NLU trained on %d examples, out-of-scope threshold %.2f", len(examples), threshold)

    def close(self) -> None:
        """Nothing to release: the model is plain memory, collected with the backend."""

    def rank(self, texts: Sequence[str], docs: Sequence[Doc]) -> list[list[IntentScore]]:
        return self.model.rankings([features(t, d) for t, d in zip(texts, docs, strict=True)])

    def cross_validate(self, examples: Sequence[Example], folds: int) -> list[list[IntentScore]]:
        return self._cross_validate(self._featurise(examples), examples, folds)

    def _featurise(self, examples: Sequence[Example]) -> list[Features]:
        texts = [normalise(ex.text) for ex in examples]
        return [
            features(t, d)
            for t, d in zip(texts, spacy_model.analyse_many(texts, self.spacy_name), strict=True)
        ]

    def _cross_validate(
        self, items: Sequence[Features], examples: Sequence[Example], folds: int
    ) -> list[list[IntentScore]]:
        gold = np.array([ex.intent for ex in examples])
        out: list[list[IntentScore]] = [[] for _ in examples]
        splitter = StratifiedKFold(n_splits=folds, shuffle=True, random_state=self.config.seed)
        for train, test in splitter.split(np.zeros(len(gold)), gold):
            model = IntentModel(self.config).fit([items[i] for i in train], gold[train])
            for i, ranking in zip(test, model.rankings([items[i] for i in test]), strict=True):
                out[i] = ranking
        return out
