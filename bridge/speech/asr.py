"""Offline speech recognition with pocketsphinx: a grammar of teaching sentences, the general LM as fallback.

Two pocketsphinx Decoders over the same acoustic model hold three searches (the phone loop has a
decoder of its own, so it runs beside the grammar search while the user speaks: ``begin``, ``feed``,
``finish``; only the tail of both is left when the speech ends):

* ``grammar`` — the JSGF grammar of bridge.speech.grammar (written to a file: pocketsphinx crashes
  the process when handed JSGF *text*);
* ``lm`` — the default US-English trigram language model, used when neither the grammar's best
  path nor its n-best list is a complete sentence (the user said something the grammar lacks);
* ``phones`` — an unconstrained phone loop, the yardstick of the confidence below.

Confidence: the probability that the transcript is an in-grammar utterance heard right, from a
logistic model over four pieces of evidence (``Evidence``), fitted on synthesised speech by
bridge.speech.calibration (``apprentice bench speech --confidence``; figures in docs/SPEECH.md):

* ``margin`` — the transcript's path score minus the phone loop's, per frame. The phone loop is
  (nearly) the best any word sequence can score, so a small deficit means the words fit the sound;
* ``unexplained_frames`` — frames the phone loop hears as speech but the transcript's path gives to
  silence or a filler. This is how out-of-grammar speech scored high before: the search matched a
  short sentence to the start ("the train leaves at noon" -> "not really") and let silence swallow
  the rest, at a good per-frame margin;
* ``grammar_path`` — whether it is the grammar search's own best path; n-best rescues and the LM
  fallback are right for "goodbye" but mostly wrong for out-of-grammar speech;
* ``words`` (counted up to 4) — the grammar's fixed per-sentence cost weighs more on short
  utterances, so a correct "hello" has a worse margin than a correct sentence; the word count
  corrects for it (before: "hello" 0.13).

Measured and left out (no gain on the held-out set): the margin per speech frame or per phone
instead of per frame, word overlap with the default LM's hypothesis, the LM's score, pocketsphinx's
lattice posterior (``Hypothesis.prob``: 0.87 for "the weather is nice today" forced to "that",
0.19 for a correct "this is a box of cookies"), the longest frames-per-phone of a word.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import re
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, NamedTuple, Protocol

import pocketsphinx

from bridge.speech.audio import SAMPLE_RATE, AudioFormatError, AudioSource, WavSource
from bridge.speech.grammar import Grammar, normalise
from bridge.speech.vad import (
    SpeechAudio,
    SpeechEnded,
    SpeechStarted,
    UtteranceEvent,
    VadConfig,
    utterance_events,
)

log = logging.getLogger(__name__)

Search = Literal["grammar", "nbest", "lm", "whisper", "none"]
_MODEL = Path(pocketsphinx.get_model_path()) / "en-us"
_MIN_COMPOUND_PART = 3
_MIN_UTTERANCE_S = 0.1
_CHOICE = "choice"  # the search over a few given sentences (``choose``)
_FILLER = re.compile(r"<sil>|<s>|</s>|\(NULL\)|\[.*\]|\+.*\+")
_PHONE_SILENCE = re.compile(r"SIL|\+.*\+")


class SpeechRecognitionError(RuntimeError):
    """The recogniser could not be set up (bad grammar, missing model)."""


@dataclass(frozen=True)
class Evidence:
    """What the confidence is computed from (see the module doc); kept on the Transcript for calibration."""

    margin: float
    grammar_path: bool
    words: int
    unexplained_frames: int


@dataclass(frozen=True)
class ConfidenceModel:
    """confidence = logistic(bias + sum of weight x feature); defaults fitted by bridge.speech.calibration."""

    bias: float = 3.02
    margin: float = 0.195
    grammar_path: float = 1.0
    words: float = -0.81
    unexplained_frames: float = -0.063
    max_words: int = 4

    def features(self, evidence: Evidence) -> tuple[float, float, float, float]:
        """The model's inputs, in the order of ``weights``."""
        return (
            evidence.margin,
            float(evidence.grammar_path),
            float(min(evidence.words, self.max_words)),
            float(evidence.unexplained_frames),
        )

    @property
    def weights(self) -> tuple[float, float, float, float]:
        return (self.margin, self.grammar_path, self.words, self.unexplained_frames)

    def confidence(self, evidence: Evidence) -> float:
        z = self.bias + sum(w * x for w, x in zip(self.weights, self.features(evidence), strict=True))
        return 1.0 / (1.0 + math.exp(-max(min(z, 50.0), -50.0)))


@dataclass(frozen=True)
class AsrConfig:
    """Recogniser settings; ``confidence`` maps the evidence to a confidence (see the module doc)."""

    sample_rate: int = SAMPLE_RATE
    confidence: ConfidenceModel = ConfidenceModel()
    use_grammar: bool = True
    nbest: int = 10
    lm_fallback: bool = True


@dataclass(frozen=True)
class Transcript:
    """What was heard: normalised text, a confidence in [0, 1], and which search produced it."""

    text: str
    confidence: float
    search: Search
    margin: float | None = None
    duration_s: float = 0.0
    evidence: Evidence | None = None

    @property
    def engine(self) -> str:
        """Which recogniser produced the text: "whisper", or "pocketsphinx" for its three searches."""
        return "whisper" if self.search == "whisper" else "pocketsphinx"

    @classmethod
    def nothing(cls, duration_s: float = 0.0) -> Transcript:
        return cls(text="", confidence=0.0, search="none", duration_s=duration_s)


class _Decoded(NamedTuple):
    """One search's hypothesis, its path score (logmath units) and its segments (word, first, last frame)."""

    text: str
    score: float
    segments: tuple[tuple[str, int, int], ...]


@dataclass
class _Streamed:
    """The utterance being fed: its samples so far, whether it is decoded as it comes (``live``) or at
    its end, and whether the searches have started on it."""

    live: bool
    audio: bytearray = field(default_factory=bytearray)
    decoding: bool = False


class SpeechRecognizer:
    """Transcribes one utterance of 16 kHz mono int16 PCM at a time, at once (``transcribe``) or fed as
    it is spoken (``begin``, ``feed``..., ``finish``). Not thread-safe: one per thread."""

    def __init__(self, grammar: Grammar, config: AsrConfig | None = None) -> None:
        self.config = config or AsrConfig()
        try:
            self._decoder = pocketsphinx.Decoder(
                loglevel="FATAL", bestpath=True, samprate=float(self.config.sample_rate)
            )
        except (ValueError, RuntimeError) as exc:
            raise SpeechRecognitionError(f"cannot load the pocketsphinx model: {exc}") from None
        self._lm_search = self._decoder.current_search()
        grammar = grammar.respelled(self._apostrophe_spellings(grammar.words()))
        self._add_compound_words(grammar.words())
        self.grammar = grammar.restricted(self._known)
        self._add_grammar_search(self.grammar)
        # The phone loop has a decoder of its own, so it can run beside the grammar search while the
        # user speaks (one decoder runs one search at a time); same acoustic model, same score units.
        try:
            self._phones = pocketsphinx.Decoder(
                loglevel="FATAL",
                allphone=str(_MODEL / "en-us-phone.lm.bin"),
                lm=None,
                samprate=float(self.config.sample_rate),
            )
        except (ValueError, RuntimeError) as exc:
            raise SpeechRecognitionError(f"cannot load the pocketsphinx phone loop: {exc}") from None
        self._utterance: _Streamed | None = None
        # Live decoding normalises the cepstra by the mean of the speech heard before; until there is
        # some, by pocketsphinx's fixed guess, with which "what is this" came out as "what is it is".
        # So the first utterance is decoded at its end, whole, by its own mean (as every one was
        # before streaming), which then carries the live decoding of the next ones.
        self._heard_speech = False

    def transcribe(self, pcm: bytes | bytearray | memoryview) -> Transcript:
        """The transcript of one utterance (already cut by voice activity detection, or a whole clip):
        the streamed form with all of it at once, so files and the live path hear alike."""
        self.begin()
        self.feed(pcm)
        return self.finish()

    def begin(self) -> None:
        """Start an utterance: ``feed`` its samples as they arrive, ``finish`` when it has ended."""
        self._utterance = _Streamed(live=self._heard_speech)

    def feed(self, pcm: bytes | bytearray | memoryview) -> None:
        """Decode the utterance's next samples now, while the user may still be speaking. The first
        ``_MIN_UTTERANCE_S`` are held back: shorter input is no word (and crashes the decoder)."""
        utterance = self._streamed()
        audio = bytes(pcm)
        if len(audio) % 2:
            raise AudioFormatError("PCM must be whole 16-bit samples (an even number of bytes)")
        utterance.audio += audio
        if not utterance.live:
            return
        if not utterance.decoding:
            if len(utterance.audio) < _MIN_UTTERANCE_S * 2 * self.config.sample_rate:
                return
            self._start_searches()
            utterance.decoding, audio = True, bytes(utterance.audio)
        self._decoder.process_raw(audio, full_utt=False)
        self._phones.process_raw(audio, full_utt=False)

    @property
    def utterance_audio(self) -> bytes:
        """The samples fed since ``begin`` (a second recogniser that needs the whole utterance reads
        them here before ``finish``)."""
        return bytes(self._streamed().audio)

    def finish(self) -> Transcript:
        """The transcript of the utterance fed since ``begin``: only the search's tail is left to do."""
        utterance = self._streamed()
        self._utterance = None
        duration = len(utterance.audio) / (2 * self.config.sample_rate)
        if duration < _MIN_UTTERANCE_S:
            return Transcript.nothing(duration)
        audio = bytes(utterance.audio)
        if not utterance.live:
            self._start_searches()
            self._decoder.process_raw(audio, full_utt=True)
            self._phones.process_raw(audio, full_utt=True)
        self._decoder.end_utt()
        self._phones.end_utt()
        self._heard_speech = True
        reference = self._hypothesis(self._phones)
        heard, search = self._grammar_result() if self.config.use_grammar else (self._hypothesis(), "lm")
        if heard is None and self.config.use_grammar:
            if not self.config.lm_fallback:
                return Transcript.nothing(duration)
            log.debug("no complete grammar sentence: using the language model")
            heard, search = self._decode(self._lm_search, audio), "lm"
        if heard is None or reference is None or not normalise(heard.text):
            return Transcript.nothing(duration)
        text = normalise(heard.text)
        evidence = Evidence(
            margin=round((heard.score - reference.score) / max(self._phones.n_frames(), 1), 3),
            grammar_path=search == "grammar",
            words=len(text.split()),
            unexplained_frames=_unexplained_frames(heard.segments, reference.segments),
        )
        confidence = self.config.confidence.confidence(evidence)
        return Transcript(text, round(confidence, 3), search, evidence.margin, duration, evidence)

    def choose(self, pcm: bytes, sentences: Sequence[str]) -> str | None:
        """Which of ``sentences`` (normalised) this recogniser's acoustics hear in ``pcm``: a search over
        just them. Sentences with a word outside its dictionary are left out; None if none is left."""
        known = [s for s in dict.fromkeys(sentences) if s and all(self._known(w) for w in s.split())]
        if not known:
            return None
        if len(known) == 1:
            return known[0]
        body = " | ".join(f"( {s} )" for s in known)
        self._add_jsgf_search(_CHOICE, f"#JSGF V1.0;\ngrammar choice;\npublic <choice> = {body};\n")
        heard = self._decode(_CHOICE, bytes(pcm))
        return normalise(heard.text) if heard is not None and normalise(heard.text) in known else None

    # --- internals -----------------------------------------------------------------------------

    def _streamed(self) -> _Streamed:
        if self._utterance is None:
            raise SpeechRecognitionError("no utterance begun: call begin() before feed() and finish()")
        return self._utterance

    def _start_searches(self) -> None:
        self._decoder.activate_search("grammar" if self.config.use_grammar else self._lm_search)
        self._decoder.start_utt()
        self._phones.start_utt()

    def _decode(self, search: str, audio: bytes) -> _Decoded | None:
        """The hypothesis of one search over a whole utterance at once (the LM fallback, ``choose``)."""
        self._decoder.activate_search(search)
        self._decoder.start_utt()
        self._decoder.process_raw(audio, full_utt=True)
        self._decoder.end_utt()
        return self._hypothesis()

    def _hypothesis(self, decoder: pocketsphinx.Decoder | None = None) -> _Decoded | None:
        """The ended utterance's best path on ``decoder`` (the main one by default), score and segments."""
        decoder = decoder or self._decoder
        hyp = decoder.hyp()
        if hyp is None or hyp.best_score <= 0.0:
            return None
        # The binding hands back exp(score); logmath.log recovers pocketsphinx's integer score.
        segments = tuple((s.word, s.start_frame, s.end_frame) for s in decoder.seg())
        return _Decoded(hyp.hypstr, float(decoder.get_logmath().log(hyp.best_score)), segments)

    def _grammar_result(self) -> tuple[_Decoded | None, Search]:
        """The best *complete* grammar sentence among the first ``nbest`` hypotheses, or None.

        When no path reaches the grammar's end, pocketsphinx returns the best partial path ("good
        bye" for "goodbye", a prefix of "good bye robot"); a complete sentence is often just behind it.
        An n-best hypothesis has no segments of its own: the best path's stand in for them.
        """
        best = self._hypothesis()
        if best is None:
            return None, "none"
        if self.grammar.accepts(best.text):
            return best, "grammar"
        logmath = self._decoder.get_logmath()
        for hyp in itertools.islice(self._decoder.nbest(), self.config.nbest):
            if hyp.best_score > 0.0 and self.grammar.accepts(hyp.hypstr):
                return _Decoded(hyp.hypstr, float(logmath.log(hyp.best_score)), best.segments), "nbest"
        return None, "none"

    def _known(self, word: str) -> bool:
        return self._decoder.lookup_word(word) is not None

    def _apostrophe_spellings(self, words: set[str]) -> dict[str, str]:
        """Dictionary spellings of words written without their apostrophe ("thats" -> "that's").

        The NLU data spells them so on purpose (typed or misheard input); the recogniser should
        output one spelling per sound, the one with the apostrophe.
        """
        spellings = {}
        for word in sorted(w for w in words if not self._known(w)):
            for cut in (1, 2):  # thats -> that's, dont -> don't, youre -> you're
                candidate = f"{word[:-cut]}'{word[-cut:]}"
                if len(word) > cut + 1 and self._known(candidate):
                    spellings[word] = candidate
                    break
        return spellings

    def _add_compound_words(self, words: set[str]) -> None:
        """Give an out-of-dictionary compound ("hairbrush") the pronunciation of its parts ("hair brush")."""
        lookup = self._decoder.lookup_word
        for word in sorted(w for w in words if not self._known(w)):
            for cut in range(_MIN_COMPOUND_PART, len(word) - _MIN_COMPOUND_PART + 1):
                head, tail = lookup(word[:cut]), lookup(word[cut:])
                if head and tail:
                    self._decoder.add_word(word, f"{head} {tail}", True)
                    log.info("pronouncing %r as %r + %r", word, word[:cut], word[cut:])
                    break

    def _add_grammar_search(self, grammar: Grammar) -> None:
        self._add_jsgf_search("grammar", grammar.to_jsgf())

    def _add_jsgf_search(self, name: str, jsgf: str) -> None:
        # pocketsphinx needs a path: passing grammar text to it crashes the interpreter.
        fd, path = tempfile.mkstemp(prefix="apprentice-", suffix=".gram")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as out:
                out.write(jsgf)
            self._decoder.add_jsgf_file(name, path)
        except RuntimeError as exc:
            raise SpeechRecognitionError(f"pocketsphinx rejected the grammar: {exc}") from None
        finally:
            os.unlink(path)


def _unexplained_frames(
    path: tuple[tuple[str, int, int], ...], phone_loop: tuple[tuple[str, int, int], ...]
) -> int:
    """Frames the phone loop hears as speech that ``path`` gives to silence or a filler word."""
    speech = {f for phone, a, b in phone_loop if not _PHONE_SILENCE.fullmatch(phone) for f in range(a, b + 1)}
    filled = {f for word, a, b in path if _FILLER.fullmatch(word) for f in range(a, b + 1)}
    return len(speech & filled)


class Recognizer(Protocol):
    """Anything that transcribes one utterance: the grammar recogniser or the open-vocabulary one,
    at once (``transcribe``) or streamed as it is spoken (``begin``, ``feed``..., ``finish``)."""

    def transcribe(self, pcm: bytes | bytearray | memoryview) -> Transcript: ...

    def begin(self) -> None: ...

    def feed(self, pcm: bytes | bytearray | memoryview) -> None: ...

    def finish(self) -> Transcript: ...


def transcripts(
    recognizer: Recognizer, source: AudioSource, vad: VadConfig | None = None
) -> Iterator[Transcript]:
    """The live path: cut ``source`` (microphone or WAV) into utterances, each one decoded while it is
    spoken; its transcript comes as soon as the VAD has seen its end."""
    for _, heard in streamed(recognizer, utterance_events(source, vad)):
        if heard.text:
            yield heard


def streamed(
    recognizer: Recognizer, events: Iterable[UtteranceEvent]
) -> Iterator[tuple[SpeechEnded, Transcript]]:
    """Each utterance of ``events`` (where its speech lay) and its transcript, the recogniser fed
    each chunk as it comes."""
    for event in events:
        if isinstance(event, SpeechStarted):
            recognizer.begin()
        elif isinstance(event, SpeechAudio):
            recognizer.feed(event.pcm)
        else:
            yield event, recognizer.finish()


def transcribe_wav(path: Path | str, grammar: Grammar, vad: VadConfig | None = None) -> Transcript:
    """Transcribe the first utterance of a 16 kHz mono WAV file through the live path (VAD, then ASR)."""
    return transcribe_source_first(SpeechRecognizer(grammar), path, vad)


def transcribe_source_first(
    recognizer: Recognizer, path: Path | str, vad: VadConfig | None = None
) -> Transcript:
    """Like transcribe_wav with an existing recogniser (building one loads the models: about 1 s)."""
    with WavSource(path) as source:
        return next(transcripts(recognizer, source, vad), Transcript.nothing())
