"""The one definition of an object label's canonical text, for all that stores or compares labels.

A label arrives from many places: the entity extractor, a typed answer, a scripted dialogue's category id
("laundry_detergent"), a memory request, the speech grammar. If each normalised it its own way, "The Mug",
"mug " and "my mug" would be three objects. The libraries may not import each other, so this module is
the owner and the bridge maps labels through it before they reach the dialogue, the memory or the grammar.
"""

from __future__ import annotations

import re
import unicodedata

MAX_LABEL_CHARS = 60  # a spoken object name; longer text is a sentence, not a label
_LEADING = re.compile(r"^(?:(?:a|an|the|this|that|these|those|my|your|our|his|her|their|some)(?:\s+|$))+")
_EDGE = " \t.,;:!?\"'()[]{}-"


def canonical_label(text: object) -> str | None:
    """``text`` as a label: NFKC, "_" as space, lower case, single spaces, no leading determiner or
    possessive, no edge punctuation; None when nothing usable is left (no letter, or too long)."""
    if not isinstance(text, str):
        return None
    clean = (
        unicodedata.normalize("NFKC", text).replace("_", " ").replace("\u2019", "'").replace("\u2018", "'")
    )
    clean = "".join(c if c.isprintable() else " " for c in clean).lower()
    clean = _LEADING.sub("", " ".join(clean.split()).strip(_EDGE)).strip(_EDGE)
    if not clean or len(clean) > MAX_LABEL_CHARS or not any(c.isalpha() for c in clean):
        return None
    return clean
