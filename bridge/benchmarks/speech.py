"""``apprentice bench speech``: the recogniser on espeak-ng speech, before and after open vocabulary.

By default: in-grammar word accuracy, share of new object names right and latency (end of speech to
transcript) of the grammar recogniser alone ("grammar", before) and of the grammar with Whisper beside
it ("open", after); bridge.speech.open_evaluation. ``--lm`` adds the grammar versus pocketsphinx's
general LM on the teaching utterances; ``--confidence`` the confidence calibration. The reproducible
commands behind the figures in docs/SPEECH.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

NAME = "speech"
HELP = "ASR on espeak-ng speech: in-grammar word accuracy, new names right, latency (grammar vs +Whisper)"
_NLU = Path(__file__).resolve().parents[2] / "corpora" / "nlu" / "nlu.yml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--nlu", type=Path, default=_NLU, help="Rasa NLU YAML the grammar is built from")
    parser.add_argument("--voice", default="en-us", help="espeak-ng voice of the --lm comparison")
    parser.add_argument("--details", action="store_true", help="include every utterance's transcript")
    parser.add_argument(
        "--only", choices=("grammar", "open"), default=None, help="measure one recogniser only"
    )
    parser.add_argument("--lm", action="store_true", help="also the grammar vs the general LM (--voice)")
    parser.add_argument(
        "--confidence",
        action="store_true",
        help="also calibrate the ASR confidence (bridge.speech.calibration; ~140 espeak-ng utterances)",
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    from bridge.speech.asr import SpeechRecognizer
    from bridge.speech.open_evaluation import measure
    from bridge.speech.open_vocabulary import OpenVocabularyRecognizer
    from bridge.speech.session import teaching_grammar

    grammar = teaching_grammar(args.nlu)
    result: dict[str, Any] = {}
    if args.only in (None, "grammar"):
        result["grammar"] = measure(SpeechRecognizer(grammar), args.details)
    if args.only in (None, "open"):
        result["open"] = measure(OpenVocabularyRecognizer(grammar), args.details)
    if args.lm:
        result["grammar_vs_lm"] = _grammar_vs_lm(args)
    if args.confidence:
        from bridge.speech.calibration import calibrate
        from dialogue.config import DialogueConfig

        result["confidence"] = calibrate(grammar, DialogueConfig().asr_min_confidence)
    return result


def _grammar_vs_lm(args: argparse.Namespace) -> dict[str, Any]:
    from bridge.speech.asr import AsrConfig
    from bridge.speech.evaluation import evaluate
    from bridge.speech.grammar import Grammar
    from bridge.speech.tts import Voice

    grammar = Grammar.from_nlu(args.nlu)
    out: dict[str, Any] = {}
    for name, config in (("grammar", AsrConfig()), ("default_lm", AsrConfig(use_grammar=False))):
        figures = evaluate(grammar, config, voice=Voice(name=args.voice))
        if not args.details:
            figures.pop("utterances")
        out[name] = figures
    return out
