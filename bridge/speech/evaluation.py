"""Word accuracy of the recogniser on synthesised teaching utterances: grammar versus general LM.

Speech is synthesised with espeak-ng and given a faint noise floor (a real microphone never
delivers digital silence, and pocketsphinx's features degrade on exact zeros), then cut by the
voice activity detector and recognised, exactly as in a spoken conversation.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bridge.speech.asr import AsrConfig, Search, SpeechRecognizer, Transcript
from bridge.speech.audio import SAMPLE_RATE, WavSource, write_wav
from bridge.speech.grammar import Grammar, normalise
from bridge.speech.tts import EspeakSpeaker, Voice
from bridge.speech.vad import utterances

# What a teacher says in the paper's scenario, in and out of the NLU examples' exact wording.
TEACHING_UTTERANCES = (
    "what is this",
    "this is a box of cookies",
    "this is a mug",
    "this is my coffee mug",
    "that's a water bottle",
    "it's a banana",
    "this is a tennis ball",
    "yes",
    "no",
    "yes it is a box of cookies",
    "no it's a stapler",
    "do you know what this is",
    "what am i holding",
    "can you recognize this",
    "this is called a pencil case",
    "forget the mug",
    "what do you know",
    "hello robot",
    "goodbye",
    "that's right",
    "no that's wrong",
    "this is a jar of honey",
)


@dataclass(frozen=True)
class Result:
    reference: str
    transcript: Transcript
    errors: int

    def to_json(self) -> dict[str, Any]:
        t = self.transcript
        return {
            "said": self.reference,
            "heard": t.text,
            "search": t.search,
            "confidence": t.confidence,
            "margin": t.margin,
            "word_errors": self.errors,
        }


def _joined(parts: list[Transcript]) -> Transcript:
    """One transcript for a sentence the VAD cut into several pieces (or none)."""
    if len(parts) == 1:
        return parts[0]
    if not parts:
        return Transcript.nothing()
    search: Search = "grammar" if all(p.search == "grammar" for p in parts) else parts[-1].search
    text = " ".join(p.text for p in parts if p.text)
    return Transcript(text, min(p.confidence for p in parts), search, None, sum(p.duration_s for p in parts))


def label_accuracy(results: Sequence[Result], labels: Sequence[str]) -> float | None:
    """Of the utterances naming an object, the fraction whose transcript names the same one.

    What the teaching dialogue needs most: "it is a mug" for "this is a mug" still teaches a mug.
    """
    named = [(r, _label_in(r.reference, labels)) for r in results]
    named = [(r, label) for r, label in named if label]
    if not named:
        return None
    return round(sum(_label_in(r.transcript.text, labels) == label for r, label in named) / len(named), 3)


def _label_in(text: str, labels: Sequence[str]) -> str | None:
    """The longest label that occurs in ``text`` as whole words."""
    padded = f" {text} "
    found = [label for label in labels if f" {label} " in padded]
    return max(found, key=len) if found else None


def word_errors(reference: str, hypothesis: str) -> int:
    """Word-level Levenshtein distance (substitutions + insertions + deletions)."""
    ref, hyp = reference.split(), hypothesis.split()
    row = list(range(len(hyp) + 1))
    for i, r in enumerate(ref, 1):
        previous, row[0] = row[0], i
        for j, h in enumerate(hyp, 1):
            previous, row[j] = row[j], min(row[j] + 1, row[j - 1] + 1, previous + (r != h))
    return row[-1]


def with_noise_floor(pcm: bytes, rms: float = 20.0, seed: int = 0) -> bytes:
    """``pcm`` plus Gaussian noise of ``rms`` (int16 units; 20 is about -64 dBFS), reproducibly."""
    samples = np.frombuffer(pcm, dtype=np.int16).astype(np.float64)
    samples += np.random.default_rng(seed).normal(0.0, rms, samples.size)
    return samples.clip(-32768, 32767).astype(np.int16).tobytes()


def synthesise_utterance(text: str, path: Path, voice: Voice | None = None, seed: int = 0) -> Path:
    """``text`` spoken by espeak-ng with 0.5 s of noise floor either side, as a 16 kHz WAV."""
    speech = EspeakSpeaker(voice).synthesise(text, path.parent)
    pad = bytes(SAMPLE_RATE)  # 0.5 s of int16 zeros, turned into noise floor below
    write_wav(path, with_noise_floor(pad + speech + pad, seed=seed))
    return path


def evaluate(
    grammar: Grammar,
    config: AsrConfig,
    texts: Sequence[str] = TEACHING_UTTERANCES,
    voice: Voice | None = None,
) -> dict[str, Any]:
    """Word accuracy, sentence accuracy and time per utterance of one recogniser configuration."""
    recognizer = SpeechRecognizer(grammar, config)
    results: list[Result] = []
    elapsed = 0.0
    with tempfile.TemporaryDirectory(prefix="apprentice-asr-") as tmp:
        for n, text in enumerate(texts):
            wav = synthesise_utterance(text, Path(tmp) / f"{n}.wav", voice, seed=n)
            started = time.perf_counter()
            with WavSource(wav) as source:
                heard = [recognizer.transcribe(u.pcm) for u in utterances(source)]
            elapsed += time.perf_counter() - started
            transcript = _joined(heard)
            results.append(Result(normalise(text), transcript, word_errors(normalise(text), transcript.text)))
    words = sum(len(r.reference.split()) for r in results)
    return {
        "word_accuracy": round(1.0 - sum(r.errors for r in results) / words, 3),
        "sentence_accuracy": round(sum(r.errors == 0 for r in results) / len(results), 3),
        "label_accuracy": label_accuracy(results, grammar.labels),
        "seconds_per_utterance": round(elapsed / len(results), 3),
        "utterances": [r.to_json() for r in results],
    }
