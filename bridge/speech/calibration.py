"""Utterance sets for calibrating and checking the ASR confidence: in-grammar versus out-of-grammar.

The confidence must separate a transcript that is right from one that is not: out-of-grammar
speech forced onto a grammar sentence, or an in-grammar sentence misheard. Two disjoint sets are
built reproducibly (fixed seeds): ``calibration`` to choose the parameters, ``held_out`` to report
on. In-grammar utterances are the NLU phrasings of the recogniser's grammar with a label in the
object slot, half of them one or two words long (the short ones were the weak spot: "hello" got
0.13); out-of-grammar utterances are unrelated sentences, short words and pangrams written here.
"""

from __future__ import annotations

import random
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bridge.speech.asr import ConfidenceModel, Evidence, SpeechRecognizer, Transcript
from bridge.speech.audio import WavSource
from bridge.speech.evaluation import synthesise_utterance
from bridge.speech.grammar import SLOT, Grammar, normalise
from bridge.speech.tts import Voice
from bridge.speech.vad import utterances

VOICES = ("en-us", "en-gb")
_SHORT_WORDS = 2
_SAME_SPELLING = {"okay": "ok"}  # one sound, two grammar spellings: either is heard right

OUT_OF_GRAMMAR_CALIBRATION = (
    "seventeen",
    "elephant",
    "tomorrow",
    "purple",
    "wednesday",
    "maybe later",
    "turn left",
    "very good",
    "happy birthday",
    "call my mother",
    "the five boxing wizards jump quickly",
    "pack my box with five dozen liquor jugs",
    "please open the window and then close the door",
    "the weather is nice today",
    "i would like a cup of tea",
    "where did you put my keys",
    "my sister lives in chicago",
    "can you play some music",
    "it is raining outside",
    "dinner will be ready at seven",
    "how old are you",
    "the train leaves at noon",
    "put the book on the shelf",
    "i lost my phone again",
    "the cat is sleeping on the sofa",
    "we need more milk",
    "turn off the lights",
    "how much does it cost",
)

OUT_OF_GRAMMAR_HELD_OUT = (
    "eleven",
    "giraffe",
    "yesterday",
    "seventy",
    "saturday",
    "not now",
    "go straight",
    "sounds great",
    "good luck",
    "send a message to john",
    "the quick brown fox jumps over the lazy dog",
    "sphinx of black quartz judge my vow",
    "how vexingly quick daft zebras jump",
    "the garden needs water",
    "i am going to the store",
    "what time does the movie start",
    "my brother plays the guitar",
    "set an alarm for six",
    "it is very cold in here",
    "lunch is on the table",
    "where do you live",
    "the bus was late this morning",
    "close the kitchen door",
    "i forgot my umbrella",
    "the dog is barking at the mailman",
    "we are out of bread",
    "turn up the volume",
    "how far is the airport",
)


@dataclass(frozen=True)
class Sample:
    """One utterance to synthesise: its text, whether the grammar holds it, the espeak-ng voice, a seed."""

    text: str
    in_grammar: bool
    voice: str
    seed: int


def calibration_sets(
    grammar: Grammar, in_grammar: int = 40, seed: int = 7
) -> tuple[tuple[Sample, ...], tuple[Sample, ...]]:
    """(calibration, held_out): disjoint grammar sentences, disjoint out-of-grammar lists.

    ``grammar`` should be the recogniser's own (``SpeechRecognizer.grammar``), fitted to its
    dictionary, so every in-grammar sample can in principle be heard exactly.
    """
    rng = random.Random(seed)
    short = [s for s in grammar.sentences if len(s.split()) <= _SHORT_WORDS]
    long = [s for s in grammar.sentences if len(s.split()) > _SHORT_WORDS]
    rng.shuffle(short)
    rng.shuffle(long)
    halves = []
    for part, oog in enumerate((OUT_OF_GRAMMAR_CALIBRATION, OUT_OF_GRAMMAR_HELD_OUT)):
        n_short = in_grammar // 2
        chosen = short[part::2][:n_short] + long[part::2][: in_grammar - n_short]
        texts = [(_filled(s, grammar.labels, rng), True) for s in chosen]
        texts += [(t, False) for t in oog if not grammar.accepts(t)]
        base = 1000 * (part + 1)
        halves.append(
            tuple(Sample(t, inside, VOICES[n % len(VOICES)], base + n) for n, (t, inside) in enumerate(texts))
        )
    return halves[0], halves[1]


def _filled(sentence: str, labels: Sequence[str], rng: random.Random) -> str:
    """``sentence`` with a label of the right article ("a mug", "an apple") in each object slot."""

    def label(match: re.Match[str]) -> str:
        article = match.group(1)
        fits = [x for x in labels if article is None or (x[0] in "aeiou") == (article.strip() == "an")]
        return (article or "") + rng.choice(fits or list(labels))

    return re.sub(rf"(\ban? )?{re.escape(SLOT)}", label, sentence)


@dataclass(frozen=True)
class Observation:
    """A sample and what the recogniser made of it (pieces the VAD cut apart are joined)."""

    sample: Sample
    text: str
    evidence: Evidence | None

    @property
    def heard_right(self) -> bool:
        """In the grammar and transcribed right, apostrophes, word breaks and spelling variants aside."""
        return self.sample.in_grammar and _spelling(self.text) == _spelling(self.sample.text)

    @property
    def short(self) -> bool:
        return len(normalise(self.sample.text).split()) <= _SHORT_WORDS


def _spelling(text: str) -> str:
    return "".join(_SAME_SPELLING.get(w, w) for w in normalise(text).replace("'", "").split())


def observe(recognizer: SpeechRecognizer, samples: Sequence[Sample]) -> list[Observation]:
    """Synthesise every sample (espeak-ng, noise floor) and hear it through the live path (VAD, ASR)."""
    observed = []
    with tempfile.TemporaryDirectory(prefix="apprentice-calibration-") as tmp:
        for sample in samples:
            voice = Voice(name=sample.voice)
            wav = synthesise_utterance(sample.text, Path(tmp) / "said.wav", voice, sample.seed)
            with WavSource(wav) as source:
                heard = [t for t in (recognizer.transcribe(u.pcm) for u in utterances(source)) if t.text]
            observed.append(Observation(sample, " ".join(t.text for t in heard), _joined_evidence(heard)))
    return observed


def _joined_evidence(parts: Sequence[Transcript]) -> Evidence | None:
    """For a sentence the VAD cut into pieces, the least confident piece's evidence: each piece reaches
    the dialogue on its own, and the worst one decides whether the robot asks again."""
    pieces = [(p.confidence, p.evidence) for p in parts if p.evidence is not None]
    return min(pieces, key=lambda piece: piece[0])[1] if pieces else None


def fit(observations: Sequence[Observation], max_words: int = ConfidenceModel.max_words) -> ConfidenceModel:
    """Logistic regression (scikit-learn, L2 with C=1) of heard-right on the evidence."""
    from sklearn.linear_model import LogisticRegression

    shape = ConfidenceModel(max_words=max_words)
    heard = [o for o in observations if o.evidence is not None]
    if len({o.heard_right for o in heard}) < 2:
        raise ValueError("calibration needs utterances heard right and utterances heard wrong")
    features = [shape.features(o.evidence) for o in heard if o.evidence is not None]
    model = LogisticRegression(C=1.0, max_iter=1000).fit(features, [o.heard_right for o in heard])
    margin, grammar_path, words, unexplained = (round(float(w), 3) for w in model.coef_[0])
    return ConfidenceModel(
        bias=round(float(model.intercept_[0]), 3),
        margin=margin,
        grammar_path=grammar_path,
        words=words,
        unexplained_frames=unexplained,
        max_words=max_words,
    )


def report(observations: Sequence[Observation], model: ConfidenceModel, threshold: float) -> dict[str, Any]:
    """AUROC of the confidence for heard-right versus not, and the error rates at ``threshold``.

    ``repeat_right``: the share of right transcripts the dialogue would ask to repeat;
    ``accept_wrong``: the share of wrong ones (out-of-grammar speech, misheard) it would act on.
    An utterance that gave no transcript counts as confidence 0.
    """
    scored = [(model.confidence(o.evidence) if o.evidence else 0.0, o) for o in observations]
    result: dict[str, Any] = {"utterances": len(scored), "heard_right": sum(o.heard_right for _, o in scored)}
    right, wrong = [c for c, o in scored if o.heard_right], [c for c, o in scored if not o.heard_right]
    result["auroc"] = _auroc(right, wrong)
    for name, part in (("all", scored), ("short", [x for x in scored if x[1].short])):
        right = [c for c, o in part if o.heard_right]
        wrong = [c for c, o in part if not o.heard_right]
        result[f"repeat_right_{name}"] = _share(sum(c < threshold for c in right), len(right))
        result[f"accept_wrong_{name}"] = _share(sum(c >= threshold for c in wrong), len(wrong))
    return result


def _auroc(positives: Sequence[float], negatives: Sequence[float]) -> float | None:
    """The chance that a random right transcript outscores a random wrong one (ties count half)."""
    if not positives or not negatives:
        return None
    wins = sum((p > n) + 0.5 * (p == n) for p in positives for n in negatives)
    return round(wins / (len(positives) * len(negatives)), 3)


def _share(count: int, total: int) -> str:
    return f"{count}/{total}"


def calibrate(grammar: Grammar, threshold: float, in_grammar: int = 40) -> dict[str, Any]:
    """Fit on the calibration set; report the default model and the refit one on the held-out set."""
    recognizer = SpeechRecognizer(grammar)
    calibration, held_out = calibration_sets(recognizer.grammar, in_grammar)
    refit = fit(observe(recognizer, calibration))
    held = observe(recognizer, held_out)
    return {
        "threshold": threshold,
        "calibration_utterances": len(calibration),
        "refit": dict(vars(refit)),
        "held_out_default": report(held, recognizer.config.confidence, threshold),
        "held_out_refit": report(held, refit, threshold),
    }
