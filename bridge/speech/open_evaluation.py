"""How well the recogniser hears names nobody listed, and how long the user waits for it.

The measurement behind ``apprentice bench speech`` (figures in docs/SPEECH.md): espeak-ng speech in
several voices and speeds, with a faint noise floor, cut by the VAD and recognised as in a spoken
conversation, once by the grammar recogniser alone (before) and once by the open-vocabulary one
(after). Three figures:

* in-grammar word accuracy on the teaching utterances (bridge.speech.evaluation);
* the share of **new** object names (none of them in the NLU data or the synthetic scene) whose
  transcript contains the name — what teaching a new object by voice needs — overall and in its
  development and held-out halves (``held_out``);
* latency from the end of speech to the transcript, wall and CPU. The WAV is delivered at real time,
  as a microphone would (``RealTimeSource``), and the recogniser decodes while the speech arrives;
  the latency counts from the moment the last speech sample (where the VAD put the end) arrived, so
  it holds the VAD's wait for the end (its window and margin) and what is left of the recognition.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bridge.speech.asr import Recognizer, Transcript, streamed
from bridge.speech.audio import RealTimeSource, WavSource
from bridge.speech.evaluation import TEACHING_UTTERANCES, synthesise_utterance, word_errors
from bridge.speech.grammar import normalise
from bridge.speech.tts import Voice
from bridge.speech.vad import utterance_events

# Household objects absent from corpora/nlu/*.yml and the synthetic scene (a test checks it).
NEW_OBJECT_NAMES = (
    "doormat", "corkscrew", "nutcracker", "sieve", "thermos", "spirit level", "screwdriver",
    "tape measure", "paintbrush", "highlighter", "stopwatch", "hair dryer", "doorstop", "coaster",
    "jigsaw puzzle", "yoga mat", "pillow", "blanket", "flower vase", "picture frame", "alarm clock",
    "teddy bear", "baseball cap", "sunglasses", "hand mirror", "nail file", "hair clip", "razor",
    "comb", "sewing kit", "thimble", "battery", "light bulb", "extension cord", "power bank",
    "keyboard", "calendar", "envelope", "postcard", "paper clip", "rubber band", "pencil sharpener",
    "eraser", "ruler", "funnel", "whistle", "harmonica", "tambourine", "magnifying glass", "compass",
    "binoculars", "frisbee", "skipping rope", "piggy bank", "snow globe", "candlestick", "mop",
    "bucket", "broom", "feather duster",
)  # fmt: skip
_TEMPLATES = ("this is {a} {name}", "it's {a} {name}", "learn the {name}", "that is {a} {name}")
# espeak-ng voices and speeds (words per minute): two accents, slow to brisk.
VOICES = (Voice("en-us", 160), Voice("en-gb", 160), Voice("en-us", 130), Voice("en-gb", 200))


@dataclass(frozen=True)
class Heard:
    """One utterance through the live path: the transcript and what waiting for it cost."""

    said: str
    transcript: Transcript
    latency_s: float  # the end of speech (as the VAD saw it) has arrived -> transcript, wall time
    cpu_s: float  # recognition CPU time of this process (all its threads), while speaking and after


def hear(recognizer: Recognizer, wav: Path, said: str) -> Heard:
    """``wav`` through VAD and ``recognizer`` as from a microphone (``RealTimeSource``: the recogniser
    decodes while the speech arrives); pieces the VAD cut apart are joined. Latency counts from the
    moment the last speech sample arrived, so the VAD's wait for the end is in it."""
    heard: list[Transcript] = []
    latency = 0.0
    cpu_started = time.process_time()
    with WavSource(wav) as wav_source:
        source = RealTimeSource(wav_source)
        for ended, transcript in streamed(recognizer, utterance_events(source)):
            latency = time.perf_counter() - source.arrival(ended.end_s)
            if transcript.text:
                heard.append(transcript)
    cpu = time.process_time() - cpu_started
    if not heard:
        return Heard(said, Transcript.nothing(), latency, cpu)
    texts, least_sure = " ".join(t.text for t in heard), min(t.confidence for t in heard)
    return Heard(said, Transcript(texts, least_sure, heard[-1].search, None, 0.0), latency, cpu)


def name_utterances(names: Sequence[str] = NEW_OBJECT_NAMES) -> list[tuple[str, str, Voice]]:
    """(sentence, name, voice) for every name: templates and voices taken in turn."""
    out = []
    for i, name in enumerate(names):
        article = "an" if name[0] in "aeiou" else "a"
        sentence = _TEMPLATES[i % len(_TEMPLATES)].format(a=article, name=name)
        out.append((sentence, name, VOICES[i % len(VOICES)]))
    return out


def held_out(index: int) -> bool:
    """Whether the ``index``-th new name is in the held-out half: blocks of four names (one of each
    carrier and voice) alternate, development first. Fixed before the third pass looked at any
    error; anything tuned on this bench is tuned on the development half only."""
    return (index // len(VOICES)) % 2 == 1


def name_right(transcript: str, name: str) -> bool:
    """Whether the transcript contains the name, blind to word breaks ("paint brush" = "paintbrush")."""
    return _letters(name) in _letters(transcript)


def _letters(text: str) -> str:
    return "".join(c for c in normalise(text) if c.isalpha())


def measure(recognizer: Recognizer, details: bool = False) -> dict[str, Any]:
    """In-grammar word accuracy, new names right and latency of one recogniser."""
    with tempfile.TemporaryDirectory(prefix="apprentice-open-asr-") as tmp:
        grammar_heard = list(_hear_all(recognizer, Path(tmp), _in_grammar_utterances()))
        named = name_utterances()
        names_heard = list(_hear_all(recognizer, Path(tmp), [(s, v) for s, _, v in named]))
    words = sum(len(normalise(h.said).split()) for h in grammar_heard)
    errors = sum(word_errors(normalise(h.said), h.transcript.text) for h in grammar_heard)
    right = [name_right(h.transcript.text, name) for h, (_, name, _) in zip(names_heard, named, strict=True)]
    every = grammar_heard + names_heard
    result: dict[str, Any] = {
        "in_grammar_word_accuracy": round(1.0 - errors / words, 3),
        "in_grammar_utterances": len(grammar_heard),
        "new_names_right": round(sum(right) / len(right), 3),
        "new_names": len(right),
        "new_names_right_development": _share([r for i, r in enumerate(right) if not held_out(i)]),
        "new_names_right_held_out": _share([r for i, r in enumerate(right) if held_out(i)]),
        "latency_s": _quantiles([h.latency_s for h in every]),
        "cpu_s": _quantiles([h.cpu_s for h in every]),
        "engines": _count(h.transcript.engine for h in every),
    }
    if details:
        result["utterances"] = [_detail(h) for h in every]
    return result


def _in_grammar_utterances() -> list[tuple[str, Voice]]:
    """The teaching utterances in the first two voices."""
    return [(text, voice) for voice in VOICES[:2] for text in TEACHING_UTTERANCES]


def _hear_all(recognizer: Recognizer, workdir: Path, items: Sequence[tuple[str, Voice]]) -> Iterator[Heard]:
    for n, (text, voice) in enumerate(items):
        wav = synthesise_utterance(text, workdir / f"{n}.wav", voice, seed=n)
        yield hear(recognizer, wav, text)
        wav.unlink()


def _share(right: Sequence[bool]) -> str:
    return f"{sum(right)}/{len(right)}"


def _quantiles(values: Sequence[float]) -> dict[str, float]:
    ordered = sorted(values)
    return {
        "p50": round(statistics.median(ordered), 3),
        "p95": round(ordered[min(len(ordered) - 1, int(0.95 * len(ordered)))], 3),
        "mean": round(statistics.fmean(ordered), 3),
    }


def _count(engines: Iterator[str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for engine in engines:
        out[engine] = out.get(engine, 0) + 1
    return out


def _detail(heard: Heard) -> dict[str, Any]:
    t = heard.transcript
    return {
        "said": heard.said,
        "heard": t.text,
        "confidence": t.confidence,
        "engine": t.engine,
        "latency_s": round(heard.latency_s, 3),
    }
