"""NLU fixtures: one trained builtin backend per test session (training takes seconds)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from nlu import corpus
from nlu.builtin import BuiltinBackend


@pytest.fixture(scope="session")
def builtin() -> Iterator[BuiltinBackend]:
    with BuiltinBackend(corpus.load(corpus.TRAIN_FILE)) as backend:
        yield backend
