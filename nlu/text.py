"""Input hygiene: whatever arrives (ASR output, a pasted novel, control bytes), the NLU sees clean text.

Speech recognisers drop apostrophes ("thats a mug", "whats this"); the dependency parser then misreads
the sentence, so contractions that are not English words without their apostrophe are repaired here.
"its" is a real word (the possessive) and is handled by the entity extractor, which can see the parse.
"""

from __future__ import annotations

import re
import unicodedata

MAX_CHARS = 500  # utterances are short; longer input is cut so one parse stays cheap

_APOSTROPHE_LESS = {
    "thats": "that's",
    "whats": "what's",
    "wats": "what's",
    "theres": "there's",
    "heres": "here's",
    "dont": "don't",
    "doesnt": "doesn't",
    "isnt": "isn't",
    "youre": "you're",
    "youve": "you've",
    "ive": "I've",
    "im": "I'm",
}
_WORD = re.compile(r"[A-Za-z]+")
_SPACES = re.compile(r"\s+")


def normalise(text: str) -> str:
    """NFKC, printable characters only, single spaces, curly quotes straightened, at most MAX_CHARS."""
    text = unicodedata.normalize("NFKC", text).replace("\u2019", "'").replace("\u2018", "'")
    text = "".join(c if c.isprintable() else " " for c in text)
    text = _SPACES.sub(" ", text).strip()[:MAX_CHARS]
    return _WORD.sub(lambda m: _APOSTROPHE_LESS.get(m.group(0).lower(), m.group(0)), text)


def has_words(text: str) -> bool:
    """False for text with nothing to classify (empty, only punctuation, only symbols or emoji)."""
    return any(c.isalnum() for c in text)
