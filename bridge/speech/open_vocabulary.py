"""The grammar for commands, Whisper for names: one recogniser that hears names nobody listed.

pocketsphinx with the NLU grammar is fast and exact on the sentences people say to the robot, but it
forces any object name onto one of the labels it lists ("this is a spirit level" comes out as some
known label). Its calibrated confidence is the probability that the utterance is *in the grammar and
heard right*, so it is the router:

* a complete grammar sentence heard with confidence >= ``accept`` ("what is this", "yes", "this is a
  mug") is taken as it is: commands and known names stay fast and exact;
* everything else — a name the grammar does not list (measured: 57 of 60 new names scored < 0.5), the
  n-best rescue, no grammar sentence at all, any low confidence — is transcribed again by Whisper,
  biased towards the known labels (``hotwords``). When Whisper and the grammar heard the same
  sentence with a similar name ("this is a tea kettle" / "this is a tea cattle"), the grammar's known
  spelling wins, and so do the grammar's words when Whisper heard its whole sentence spelled or split
  differently ("good bye" / "goodbye"); otherwise Whisper's words do.

Measured (docs/SPEECH.md): sending every sentence that names an object to Whisper, as first built, cost
in-grammar word accuracy (0.833 -> 0.72: Whisper tiny hears espeak's "box of cookies" as "mark some
cookies") for 0.55 instead of 0.50 new names right.

The confidence of the result is the grammar's calibrated one or Whisper's (bridge.speech.whisper), on
the same scale, so the dialogue's one "please repeat" threshold covers both engines.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import replace
from pathlib import Path

from bridge.speech.asr import AsrConfig, Recognizer, SpeechRecognizer, Transcript, transcripts
from bridge.speech.audio import WavSource
from bridge.speech.grammar import Grammar
from bridge.speech.whisper import WhisperConfig, WhisperRecognizer, WhisperResult
from nlu.labels import canonical_label

ACCEPT = 0.5  # the dialogue's asr_min_confidence: a command below it is worth a second opinion
_SAME_NAME = 0.75  # letter similarity above which Whisper's name is the grammar's known label
# Letter similarity of whole sentences above which Whisper heard the grammar's sentence, spelled or
# split differently ("good bye" / "goodbye"): the grammar's words are kept.
_SAME_SENTENCE = 0.9


class OpenVocabularyRecognizer:
    """``transcribe(pcm) -> Transcript`` over pocketsphinx's grammar and Whisper (see the module doc)."""

    def __init__(
        self,
        grammar: Grammar,
        asr: AsrConfig | None = None,
        whisper: WhisperConfig | None = None,
        accept: float = ACCEPT,
    ) -> None:
        # No trigram-LM fallback: what the grammar cannot parse goes to Whisper, which hears it better
        # (the LM search cost ~0.5 s of CPU for a transcript Whisper replaced anyway).
        self.grammar_recognizer = SpeechRecognizer(grammar, asr or AsrConfig(lm_fallback=False))
        self.whisper = WhisperRecognizer(whisper)
        self.labels: tuple[str, ...] = grammar.labels
        self.accept = accept

    @property
    def grammar(self) -> Grammar:
        return self.grammar_recognizer.grammar

    def learn_labels(self, labels: Iterable[str]) -> None:
        """Labels learned at run time: Whisper favours them at once (the grammar needs a rebuild).
        They go last, so they stay within the hotword prompt when it is full (latest kept)."""
        learned = [c for c in (canonical_label(label) for label in labels) if c]
        self.labels = tuple(dict.fromkeys([*(x for x in self.labels if x not in learned), *learned]))

    def transcribe(self, pcm: bytes | bytearray | memoryview) -> Transcript:
        self.begin()
        self.feed(pcm)
        return self.finish()

    def begin(self) -> None:
        """Start an utterance: the grammar search runs on each ``feed`` while the user speaks."""
        self.grammar_recognizer.begin()

    def feed(self, pcm: bytes | bytearray | memoryview) -> None:
        self.grammar_recognizer.feed(pcm)

    def finish(self) -> Transcript:
        """The grammar's transcript, or (not a confident command) Whisper's, reconciled with it; the
        Whisper pass needs the whole utterance, so it runs once the speech has ended."""
        audio = self.grammar_recognizer.utterance_audio
        heard = self.grammar_recognizer.finish()
        if heard.search == "none" and heard.duration_s < 0.1:
            return heard
        if self._is_command(heard):
            return heard
        second = self.whisper.transcribe(audio, self.labels)
        if not second.text:
            return heard
        return _reconciled(heard, self._chosen(audio, second), self.grammar.labels)

    def _chosen(self, audio: bytes, second: WhisperResult) -> WhisperResult:
        """Whisper's hypothesis that pocketsphinx's acoustics hear best (a second acoustic model on
        the beam's few sentences). One with a word outside pocketsphinx's dictionary drops out ("this
        is a doormet"; "this is a door mat" stays); when all do, Whisper's best is kept. The confidence
        stays that of Whisper's best: how sure the beam was, not calibrated for the one chosen."""
        if not second.alternatives:
            return second
        choice = self.grammar_recognizer.choose(audio, [second.text, *second.alternatives])
        return replace(second, text=choice) if choice else second

    def _is_command(self, heard: Transcript) -> bool:
        """A grammar sentence the calibrated confidence says was heard right: no second opinion."""
        return heard.search == "grammar" and heard.confidence >= self.accept


def _reconciled(heard: Transcript, second: WhisperResult, labels: tuple[str, ...]) -> Transcript:
    """The grammar's sentence when Whisper heard the same words and a similar name, else Whisper's."""
    whisper = Transcript(second.text, second.confidence, "whisper", None, heard.duration_s, None)
    complete = heard.search in ("grammar", "nbest")  # a whole grammar sentence (best path or n-best)
    if complete and _similarity(heard.text, second.text) >= _SAME_SENTENCE:
        return replace(heard, confidence=max(heard.confidence, second.confidence))  # "good bye"
    span = _label_span(heard.text, labels) if heard.search == "grammar" else None
    if span is None:
        return whisper
    words, (start, end) = heard.text.split(), span
    before, name, after = words[:start], " ".join(words[start:end]), words[end:]
    other = second.text.split()
    if other[: len(before)] != before or (after and other[len(other) - len(after) :] != after):
        return whisper
    their_name = " ".join(other[len(before) : len(other) - len(after)])
    if _similarity(name, their_name) < _SAME_NAME:
        return whisper
    return replace(heard, confidence=max(heard.confidence, second.confidence))


def _label_span(text: str, labels: Iterable[str]) -> tuple[int, int] | None:
    """Word positions of the longest known label in ``text``, or None."""
    words = text.split()
    best: tuple[int, int] | None = None
    for label in labels:
        size = len(label.split())
        for i in range(len(words) - size + 1):
            if words[i : i + size] == label.split() and (best is None or size > best[1] - best[0]):
                best = (i, i + size)
    return best


def _similarity(a: str, b: str) -> float:
    """Letter similarity, blind to spaces and apostrophes ("teapot" = "tea pot")."""
    return difflib.SequenceMatcher(None, _letters(a), _letters(b)).ratio()


def _letters(text: str) -> str:
    return "".join(c for c in text if c.isalpha())


def transcribe_file(recognizer: Recognizer, path: Path | str) -> Transcript:
    """Every utterance of a recorded 16 kHz mono WAV through the live path (VAD, then ``recognizer``),
    joined into one transcript whose confidence is its least sure part's."""
    with WavSource(path) as source:
        parts = list(transcripts(recognizer, source))
    if not parts:
        return Transcript.nothing()
    text = " ".join(p.text for p in parts)
    engine = next((p.search for p in parts if p.search == "whisper"), parts[-1].search)
    return Transcript(text, min(p.confidence for p in parts), engine, None, sum(p.duration_s for p in parts))
