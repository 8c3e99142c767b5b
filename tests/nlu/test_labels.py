from __future__ import annotations

import pytest

from nlu import MAX_LABEL_CHARS, canonical_label


@pytest.mark.parametrize(
    ("text", "label"),
    [
        ("mug", "mug"),
        ("The Mug", "mug"),
        ("  my   coffee_mug. ", "coffee mug"),
        ("laundry_detergent", "laundry detergent"),
        ("an apple!", "apple"),
        ("that tea kettle", "tea kettle"),
        ("Box of Cookies", "box of cookies"),
        ("\u2018sock\u2019", "sock"),
        ("tv\tremote", "tv remote"),
    ],
)
def test_canonical_label(text: str, label: str) -> None:
    assert canonical_label(text) == label


@pytest.mark.parametrize(
    "text", ["", "   ", "!!", "42", "the", "a " * 3, "x" * (MAX_LABEL_CHARS + 1), None, 7]
)
def test_unusable_labels_are_none(text: object) -> None:
    assert canonical_label(text) is None


def test_canonical_is_idempotent() -> None:
    for text in ("The Coffee_Mug.", "my pair of scissors", "Café au lait"):
        once = canonical_label(text)
        assert once is not None and canonical_label(once) == once
