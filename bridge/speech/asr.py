"""Offline speech recognition with pocketsphinx: a grammar of teaching sentences, the general LM as fallback.

One pocketsphinx Decoder holds three searches over the same acoustic model:

* ``grammar`` — the JSGF grammar of bridge.speech.grammar (written to a file: pocketsphinx crashes
  the process when handed JSGF *text*);
* ``lm`` — the default US-English trigram language model, used when neither the grammar's best
  path nor its n-best list is a complete sentence (the user said something the grammar lacks);
* ``phones`` — an unconstrained phone loop, the yardstick of the confidence below.

Confidence. The lattice posterior pocketsphinx offers (``Hypothesis.prob``) is useless under a
small grammar: with few competitors it is high for garbage and low for correct sentences
(measured: 0.87 for "the weather is nice today" forced to "that", 0.19 for a correct "this is a
box of cookies"). Instead, the hypothesis's path score is compared with the phone loop's over
the same audio: the phone loop is (nearly) the best any word sequence can score, so a small
per-frame deficit means the words fit the sound, a large one means the search was forced onto
words that were not said. confidence = logistic((margin - midpoint) / scale), with margin the
per-frame difference of the path scores (pocketsphinx's integer log units, language weight
included); ``midpoint`` and ``scale`` were calibrated on synthesised speech (docs/SPEECH.md). A
transcript that is not the grammar search's best path (a complete sentence rescued from the
n-best list, or the LM fallback) is also multiplied by ``fallback_penalty``: measured, such
rescues are right for "goodbye" but wrong for out-of-grammar speech ("please open the window
and then close the door" became "please learn the wooden spoon" at margin -8.5), so they should
make the dialogue ask again rather than act.
"""

from __future__ import annotations

import itertools
import logging
import math
import os
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pocketsphinx

from bridge.speech.audio import SAMPLE_RATE, AudioFormatError, AudioSource, WavSource
from bridge.speech.grammar import Grammar, normalise
from bridge.speech.vad import VadConfig, utterances

log = logging.getLogger(__name__)

Search = Literal["grammar", "nbest", "lm", "none"]
_MODEL = Path(pocketsphinx.get_model_path()) / "en-us"
_MIN_COMPOUND_PART = 3
_MIN_UTTERANCE_S = 0.1


class SpeechRecognitionError(RuntimeError):
    """The recogniser could not be set up (bad grammar, missing model)."""


@dataclass(frozen=True)
class AsrConfig:
    """Recogniser settings. ``margin_*`` map the score margin to a confidence (see the module doc)."""

    sample_rate: int = SAMPLE_RATE
    margin_midpoint: float = -9.5
    margin_scale: float = 1.5
    fallback_penalty: float = 0.5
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

    @classmethod
    def nothing(cls, duration_s: float = 0.0) -> Transcript:
        return cls(text="", confidence=0.0, search="none", duration_s=duration_s)


class SpeechRecognizer:
    """Transcribes one utterance of 16 kHz mono int16 PCM at a time. Not thread-safe: one per thread."""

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
        self._decoder.add_allphone_file("phones", str(_MODEL / "en-us-phone.lm.bin"))

    def transcribe(self, pcm: bytes | bytearray | memoryview) -> Transcript:
        """The transcript of one utterance (already cut by voice activity detection, or a whole clip)."""
        audio = bytes(pcm)
        if len(audio) % 2:
            raise AudioFormatError("PCM must be whole 16-bit samples (an even number of bytes)")
        duration = len(audio) / (2 * self.config.sample_rate)
        if duration < _MIN_UTTERANCE_S:  # too short for a word (and an empty buffer crashes the decoder)
            return Transcript.nothing(duration)
        heard, search = self._decode_grammar(audio) if self.config.use_grammar else (None, "none")
        if heard is None:
            if self.config.use_grammar and not self.config.lm_fallback:
                return Transcript.nothing(duration)
            log.debug("no complete grammar sentence (%r): using the language model", heard)
            heard, search = self._decode(self._lm_search, audio), "lm"
        reference = self._decode("phones", audio)
        if heard is None or reference is None or not normalise(heard[0]):
            return Transcript.nothing(duration)
        frames = max(self._decoder.n_frames(), 1)
        margin = (heard[1] - reference[1]) / frames
        confidence = self._confidence(margin) * (1.0 if search == "grammar" else self.config.fallback_penalty)
        return Transcript(normalise(heard[0]), round(confidence, 3), search, round(margin, 3), duration)

    # --- internals -----------------------------------------------------------------------------

    def _decode(self, search: str, audio: bytes) -> tuple[str, float] | None:
        """(hypothesis, path score in logmath units) of one search over the whole utterance."""
        self._decoder.activate_search(search)
        self._decoder.start_utt()
        self._decoder.process_raw(audio, full_utt=True)
        self._decoder.end_utt()
        hyp = self._decoder.hyp()
        if hyp is None or hyp.best_score <= 0.0:
            return None
        # The binding hands back exp(score); logmath.log recovers pocketsphinx's integer score.
        return hyp.hypstr, float(self._decoder.get_logmath().log(hyp.best_score))

    def _decode_grammar(self, audio: bytes) -> tuple[tuple[str, float] | None, Search]:
        """The best *complete* grammar sentence among the first ``nbest`` hypotheses, or None.

        When no path reaches the grammar's end, pocketsphinx returns the best partial path ("good
        bye" for "goodbye", a prefix of "good bye robot"); a complete sentence is often just behind it.
        """
        best = self._decode("grammar", audio)
        if best is None:
            return None, "none"
        if self.grammar.accepts(best[0]):
            return best, "grammar"
        logmath = self._decoder.get_logmath()
        for hyp in itertools.islice(self._decoder.nbest(), self.config.nbest):
            if hyp.best_score > 0.0 and self.grammar.accepts(hyp.hypstr):
                return (hyp.hypstr, float(logmath.log(hyp.best_score))), "nbest"
        return None, "none"

    def _confidence(self, margin: float) -> float:
        z = (margin - self.config.margin_midpoint) / self.config.margin_scale
        return 1.0 / (1.0 + math.exp(-max(min(z, 50.0), -50.0)))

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
        # pocketsphinx needs a path: passing grammar text to it crashes the interpreter.
        fd, path = tempfile.mkstemp(prefix="apprentice-", suffix=".gram")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as out:
                out.write(grammar.to_jsgf())
            self._decoder.add_jsgf_file("grammar", path)
        except RuntimeError as exc:
            raise SpeechRecognitionError(f"pocketsphinx rejected the grammar: {exc}") from None
        finally:
            os.unlink(path)


def transcripts(
    recognizer: SpeechRecognizer, source: AudioSource, vad: VadConfig | None = None
) -> Iterator[Transcript]:
    """The live path: cut ``source`` (microphone or WAV) into utterances, transcribe each one."""
    for utterance in utterances(source, vad):
        heard = recognizer.transcribe(utterance.pcm)
        if heard.text:
            yield heard


def transcribe_wav(path: Path | str, grammar: Grammar, vad: VadConfig | None = None) -> Transcript:
    """Transcribe the first utterance of a 16 kHz mono WAV file through the live path (VAD, then ASR)."""
    return transcribe_source_first(SpeechRecognizer(grammar), path, vad)


def transcribe_source_first(
    recognizer: SpeechRecognizer, path: Path | str, vad: VadConfig | None = None
) -> Transcript:
    """Like transcribe_wav with an existing recogniser (building one loads the models: about 1 s)."""
    with WavSource(path) as source:
        return next(transcripts(recognizer, source, vad), Transcript.nothing())
