"""Names Whisper misspelled, respelled by sound against the general lexicon (bridge.speech.names), and
the grammar's carriers that say where a name stands."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest

from bridge.speech.asr import Transcript
from bridge.speech.grammar import Grammar
from bridge.speech.names import PHONES, Carrier, LexiconUnavailable, NameLexicon, corrected_name, distance
from bridge.speech.open_evaluation import NEW_OBJECT_NAMES, VOICES, held_out, name_utterances
from bridge.speech.open_vocabulary import OpenVocabularyRecognizer

NLU = Path(__file__).resolve().parents[2] / "corpora" / "nlu" / "nlu.yml"


@pytest.fixture(scope="module")
def lexicon() -> NameLexicon:
    return NameLexicon()


@pytest.fixture(scope="module")
def grammar() -> Grammar:
    return Grammar.from_nlu(NLU)


def name_in(lexicon: NameLexicon, heard: str, before: str, after: str = "") -> str | None:
    best = corrected_name(lexicon, Carrier(tuple(before.split()), tuple(after.split())), heard)
    return best.text if best is not None else None


def test_the_lexicon_is_general_english_not_a_list_of_objects(lexicon: NameLexicon) -> None:
    assert len(lexicon) > 20_000
    assert {"kettle", "doormat", "freedom", "history"} <= set(lexicon.nouns())
    assert "the" not in lexicon.nouns() and "of" not in lexicon.nouns()  # never seen after "a"/"the"


def test_a_misspelled_name_is_respelled_by_its_sound(lexicon: NameLexicon) -> None:
    assert name_in(lexicon, "this is a t cadle", "this is a") == "tea kettle"
    assert name_in(lexicon, "learn the not cracker", "learn the") == "nutcracker"


def test_a_name_spelled_right_stays(lexicon: NameLexicon) -> None:
    assert name_in(lexicon, "this is a thermos", "this is a") == "thermos"
    assert name_in(lexicon, "it's a blanket", "it's a") == "blanket"
    assert name_in(lexicon, "learn the stopwatch", "learn the") == "stopwatch"


def test_the_carrier_is_found_by_sound_when_whisper_heard_it_differently(lexicon: NameLexicon) -> None:
    # The grammar heard "this is a ..."; Whisper wrote the carrier as "this is the".
    assert name_in(lexicon, "this is the blanket", "this is a") == "blanket"
    assert name_in(lexicon, "learn the word blanket for this", "learn the word", "for this") == "blanket"


def test_no_name_when_nothing_is_left_for_one(lexicon: NameLexicon) -> None:
    assert name_in(lexicon, "this is a", "this is a") is None


def test_a_word_outside_the_dictionary_is_pronounced_by_espeak(lexicon: NameLexicon) -> None:
    phones = lexicon.phones("glorptash")
    assert len(phones) >= 6 and all(0 <= p < len(PHONES) for p in phones)


def test_similar_sounds_cost_less_than_different_ones(lexicon: NameLexicon) -> None:
    kettle, cadle, shovel = (lexicon.phones(w) for w in ("kettle", "cadle", "shovel"))
    assert distance(kettle, kettle) == 0.0
    assert 0.0 < distance(kettle, cadle) < distance(kettle, shovel)


def test_name_span_takes_any_words_in_a_grammar_carrier(grammar: Grammar) -> None:
    assert grammar.name_span("this is a t cadle") == (3, 5)
    assert grammar.name_span("learn the word zebra for this") == (3, 4)
    assert grammar.name_span("what is this") is None
    assert grammar.name_span("and a keyboard") is None


def test_the_recogniser_respells_whisper_names_only_where_a_name_stands(
    grammar: Grammar, lexicon: NameLexicon
) -> None:
    recognizer = OpenVocabularyRecognizer.__new__(OpenVocabularyRecognizer)
    recognizer.grammar_recognizer = type("G", (), {"grammar": grammar})()  # type: ignore[assignment]
    recognizer.labels, recognizer.names = grammar.labels, lexicon
    whisper = Transcript("this is a t cadle", 0.4, "whisper")
    unsure = Transcript("", 0.0, "none")
    assert recognizer._named(unsure, whisper).text == "this is a tea kettle"
    question = replace(whisper, text="what is this")
    assert recognizer._named(unsure, question) == question
    # Whisper's carrier is no grammar sentence: the grammar's carrier says where the name is.
    heard = Transcript("it is a mug", 0.3, "grammar")
    assert recognizer._named(heard, replace(whisper, text="it is the thermos")).text == "it is a thermos"


def test_the_halves_of_the_new_names_are_fixed_and_alike() -> None:
    named = name_utterances()
    development = [n for i, (_, n, _) in enumerate(named) if not held_out(i)]
    held = [n for i, (_, n, _) in enumerate(named) if held_out(i)]
    assert len(development) + len(held) == len(NEW_OBJECT_NAMES) and not set(development) & set(held)
    for half in (development, held):
        voices = {v for _, n, v in named if n in half}
        assert voices == set(VOICES)


def test_a_name_that_cannot_be_pronounced_stays_as_whisper_wrote_it(grammar: Grammar) -> None:
    class Mute(NameLexicon):
        def __init__(self) -> None:
            pass

        def phones(self, text: str) -> list[int]:
            raise LexiconUnavailable("espeak-ng is missing")

    recognizer = OpenVocabularyRecognizer.__new__(OpenVocabularyRecognizer)
    recognizer.grammar_recognizer = type("G", (), {"grammar": grammar})()  # type: ignore[assignment]
    recognizer.labels, recognizer.names = grammar.labels, Mute()
    whisper = Transcript("this is a t cadle", 0.4, "whisper")
    assert recognizer._named(Transcript.nothing(), whisper) == whisper
