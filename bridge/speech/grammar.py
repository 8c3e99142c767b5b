"""The speech-recognition grammar: what people say to a teaching robot, from the NLU training data.

Why a grammar: pocketsphinx's general English language model is weak on short commands (it heard
"this is a box of cookies" as "you see the box on looking"); constraining the search to the
sentences the NLU was trained on, with every ``[entity](object)`` replaced by a slot that accepts
any known object label, fixes most of those errors (docs/SPEECH.md has the figures). The grammar
is written as JSGF because pocketsphinx compiles JSGF into its finite-state search.
"""

from __future__ import annotations

import functools
import logging
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from nlu import canonical_label, corpus

log = logging.getLogger(__name__)

SLOT = "<object>"
MAX_WORDS = 25  # longer NLU examples are descriptions, left out of the grammar
_SLOT_A, _SLOT_AN = "<object_a>", "<object_an>"
_NOT_WORD = re.compile(r"[^a-z' ]+")


class GrammarError(ValueError):
    """The NLU data cannot be read, or no sentence survives normalisation."""


def normalise(text: str) -> str:
    """Lower case words and apostrophes only, single spaces: the form the recogniser outputs."""
    words = _NOT_WORD.sub(" ", text.lower().replace("-", " ")).split()
    return " ".join(w.strip("'") for w in words if w.strip("'"))


@dataclass(frozen=True)
class Grammar:
    """Sentences (``<object>`` marks the label slot) and the object labels the slot accepts."""

    sentences: tuple[str, ...]
    labels: tuple[str, ...]

    @classmethod
    def from_nlu(cls, nlu_path: Path, labels: Iterable[str] = ()) -> Grammar:
        """Every training example of a Rasa 3.x NLU file (read by nlu.corpus, the one reader of the
        format); its annotated objects join ``labels``."""
        try:
            examples = corpus.load(Path(nlu_path))
        except corpus.CorpusError as exc:
            raise GrammarError(f"cannot read NLU data: {exc}") from None
        # Nobody says a long description word for word: such examples train the NLU, not the grammar.
        sentences = [s for ex in examples if len((s := corpus.with_slot(ex, SLOT)).split()) <= MAX_WORDS]
        found_labels = [name for ex in examples for name in corpus.objects(ex)]
        return cls.build(sentences, [*found_labels, *labels])

    @classmethod
    def build(cls, sentences: Iterable[str], labels: Iterable[str]) -> Grammar:
        """Normalised, deduplicated sentences and labels (order kept, so the grammar is reproducible)."""
        norm_sentences = _unique(_normalise_with_slot(s) for s in sentences)
        norm_labels = _unique(normalise(canonical_label(label) or "") for label in labels)
        if not norm_sentences:
            raise GrammarError("the grammar has no sentences")
        if not norm_labels and any(SLOT in s for s in norm_sentences):
            raise GrammarError("sentences have an object slot but no label was given")
        return cls(sentences=norm_sentences, labels=norm_labels)

    def with_labels(self, labels: Iterable[str]) -> Grammar:
        """The same sentences with more labels (e.g. the ones the robot learned since start-up)."""
        return Grammar.build(self.sentences, [*self.labels, *labels])

    def respelled(self, spellings: dict[str, str]) -> Grammar:
        """The same grammar with words replaced by other spellings (duplicates then merge)."""

        def respell(text: str) -> str:
            return " ".join(spellings.get(w, w) for w in text.split())

        return Grammar.build([respell(s) for s in self.sentences], [respell(label) for label in self.labels])

    def restricted(self, known: Callable[[str], bool]) -> Grammar:
        """Only the sentences and labels whose every word ``known`` accepts (the recogniser's dictionary)."""
        labels = [label for label in self.labels if all(known(w) for w in label.split())]
        sentences = [s for s in self.sentences if all(w == SLOT or known(w) for w in s.split())]
        dropped = len(self.sentences) - len(sentences) + len(self.labels) - len(labels)
        if dropped:
            log.info("grammar: dropped %d sentences/labels with words outside the dictionary", dropped)
        return Grammar.build(sentences, labels)

    def words(self) -> set[str]:
        return {w for text in (*self.sentences, *self.labels) for w in text.split() if w != SLOT}

    def to_jsgf(self) -> str:
        """JSGF text with one public rule ``<utterance>`` and one rule per label slot."""
        lines = ["#JSGF V1.0;", "grammar apprentice;"]
        lines += [f"{rule} = {' | '.join(labels)};" for rule, labels in self._slots.items() if labels]
        body = " |\n    ".join(self._rule_sentences)
        lines.append(f"public <utterance> = {body};")
        return "\n".join(lines) + "\n"

    def accepts(self, text: str) -> bool:
        """Whether ``text`` (normalised) is one complete sentence of the grammar."""
        return self._pattern.fullmatch(normalise(text)) is not None

    @functools.cached_property
    def _slots(self) -> dict[str, tuple[str, ...]]:
        """The label slot, split by article: "a <object>" takes only labels that start with a consonant.

        Why: espeak's and people's "a" and "an" differ by one short vowel, and with a single slot the
        recogniser often heard "this is an box of cookies" (measured: 3 of 22 utterances).
        The first letter stands in for the first sound, so "an hour glass" is not covered.
        """
        vowel = tuple(label for label in self.labels if label[0] in "aeiou")
        consonant = tuple(label for label in self.labels if label[0] not in "aeiou")
        return {SLOT: self.labels, _SLOT_AN: vowel, _SLOT_A: consonant}

    @functools.cached_property
    def _rule_sentences(self) -> tuple[str, ...]:
        """Sentences in rule form; those whose slot has no label are left out."""
        out = []
        for sentence in self.sentences:
            text = re.sub(rf"\ban {SLOT}", f"an {_SLOT_AN}", re.sub(rf"\ba {SLOT}", f"a {_SLOT_A}", sentence))
            if all(self._slots[w] for w in text.split() if w in self._slots):
                out.append(text)
        return tuple(out)

    @functools.cached_property
    def _pattern(self) -> re.Pattern[str]:
        slots = {
            re.escape(rule): "(?:" + "|".join(re.escape(label) for label in labels) + ")"
            for rule, labels in self._slots.items()
        }
        alternatives = []
        for sentence in self._rule_sentences:
            escaped = re.escape(sentence)
            for rule, pattern in slots.items():
                escaped = escaped.replace(rule, pattern)
            alternatives.append(f"(?:{escaped})")
        return re.compile("|".join(alternatives))


def _normalise_with_slot(sentence: str) -> str:
    parts = sentence.split(SLOT)
    return f" {SLOT} ".join(normalise(p) for p in parts).strip().replace("  ", " ")


def _unique(items: Iterable[str]) -> tuple[str, ...]:
    return tuple(dict.fromkeys(i for i in items if i))
