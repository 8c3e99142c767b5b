from __future__ import annotations

from nlu.text import MAX_CHARS, has_words, normalise


def test_whitespace_control_characters_and_quotes_are_cleaned() -> None:
    assert normalise("  this\tis\x00 a\n\u2019mug\u2019  ") == "this is a 'mug'"


def test_apostrophe_less_contractions_are_repaired_but_real_words_kept() -> None:
    assert normalise("thats a mug") == "that's a mug"
    assert normalise("Whats this") == "what's this"
    assert normalise("its name is mug") == "its name is mug"  # "its" is a word: the parser decides


def test_long_text_is_cut() -> None:
    assert len(normalise("word " * 5000)) <= MAX_CHARS


def test_has_words() -> None:
    assert has_words("a") and has_words("été")
    assert not has_words("") and not has_words("?!...") and not has_words("😀 🙂")
