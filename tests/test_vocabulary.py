"""Shared words have one owner: the libraries keep literal copies only where they may not import it."""

from __future__ import annotations

from dialogue.ports import Intent
from nlu import INTENTS


def test_dialogue_knows_exactly_the_intents_the_nlu_emits() -> None:
    assert sorted(i.value for i in Intent) == sorted(INTENTS)
