from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest
import yaml

from nlu import INTENTS, corpus
from nlu.corpus import CorpusError, Example


def test_training_data_is_rasa_3_1_with_25_examples_per_intent() -> None:
    data = yaml.safe_load(corpus.TRAIN_FILE.read_text())
    assert data["version"] == "3.1"
    counts = Counter(ex.intent for ex in corpus.load(corpus.TRAIN_FILE))
    assert set(counts) == set(INTENTS)
    assert min(counts.values()) >= 25


def test_test_set_covers_every_intent_and_is_never_in_training() -> None:
    train = {ex.text.lower().strip(" .!?") for ex in corpus.load(corpus.TRAIN_FILE)}
    test = corpus.load(corpus.TEST_FILE)
    assert {ex.intent for ex in test} == set(INTENTS)
    assert [ex.text for ex in test if ex.text.lower().strip(" .!?") in train] == []


def test_inline_entity_annotation_is_stripped_and_kept() -> None:
    ex = corpus.parse_example("This is a [Box of Cookies](object) on the table", "request_learn")
    assert ex.text == "This is a Box of Cookies on the table"
    assert ex.entity == "box of cookies"


def test_dump_round_trips(tmp_path: Path) -> None:
    examples = [Example("hi", "greet", annotated="hi"), corpus.parse_example("this is a [mug](object)", "x")]
    path = tmp_path / "nlu.yml"
    path.write_text(corpus.dump(examples))
    assert [(e.text, e.intent, e.entity) for e in corpus.load(path)] == [
        ("hi", "greet", None),
        ("this is a mug", "x", "mug"),
    ]


@pytest.mark.parametrize("content", ["", "nlu: 3", "- a list", "nlu:\n- intent: x\n  examples: [1]", ": : :"])
def test_malformed_files_raise_corpus_error(tmp_path: Path, content: str) -> None:
    path = tmp_path / "bad.yml"
    path.write_text(content)
    with pytest.raises(CorpusError):
        corpus.load(path)


def test_missing_file_raises_corpus_error(tmp_path: Path) -> None:
    with pytest.raises(CorpusError):
        corpus.load(tmp_path / "absent.yml")
