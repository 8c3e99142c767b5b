"""NLU fixtures: one trained builtin backend per test session (training takes seconds), the same one
the session's in-process NLU nodes use (``builtin_nlu`` in tests/conftest.py)."""

from __future__ import annotations

import pytest

from nlu.builtin import BuiltinBackend


@pytest.fixture(scope="session")
def builtin(builtin_nlu: object) -> BuiltinBackend:
    assert isinstance(builtin_nlu, BuiltinBackend)
    return builtin_nlu
