"""Labels as the dialogue uses them: cleaned from what the user said, matched against what the memory knows.

Why here and not in the NLU: ``dialogue`` is a library that must not import ``nlu``; what reaches it may come
from a script or a port, so it cleans every label itself (the bridge maps labels through the NLU's owner).
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from dialogue.ports import KnownLabel

MAX_LABEL_CHARS = 60
_DETERMINERS = re.compile(r"^(?:(?:a|an|the|this|that|my|your|some)\s+)+")
_BARE_NAME = re.compile(r"^[^\W\d_]+(?:[ '\-][^\W\d_]+){0,3}$")


def clean_label(entity: str | None) -> str | None:
    """A label as spoken: lower case, single spaces, no determiner or end punctuation; None if unusable."""
    if entity is None:
        return None
    text = "".join(ch if ch.isprintable() else " " for ch in str(entity)).replace("_", " ").lower()
    text = _DETERMINERS.sub("", " ".join(text.split()).strip(" .,;:!?\"'"))
    if not text or len(text) > MAX_LABEL_CHARS or not any(ch.isalpha() for ch in text):
        return None
    return text


def is_bare_name(text: str) -> bool:
    """A short noun phrase of letters only ("Soda can.", "Mug."): a name when one was asked for."""
    return _BARE_NAME.match(text.rstrip(".!?")) is not None


def usable(known: Iterable[KnownLabel]) -> list[KnownLabel]:
    return [k for k in known if clean_label(k.label)]


def canonical(label: str | None, known: Iterable[KnownLabel]) -> str | None:
    """The known label that ``label`` names (itself or one of its aliases); None if it names nothing known."""
    if label is None:
        return None
    for k in known:
        if label == clean_label(k.label) or label in {clean_label(a) for a in k.aliases}:
            return k.label
    return None
