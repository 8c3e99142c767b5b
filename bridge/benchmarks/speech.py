"""``apprentice bench speech``: word accuracy of pocketsphinx with the NLU grammar vs its general LM.

``--confidence`` adds the confidence calibration (in-grammar vs out-of-grammar espeak-ng speech):
the reproducible command behind the figures in docs/SPEECH.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

NAME = "speech"
HELP = "ASR word accuracy on espeak-ng teaching utterances: grammar vs default language model"
_NLU = Path(__file__).resolve().parents[2] / "corpora" / "nlu" / "nlu.yml"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--nlu", type=Path, default=_NLU, help="Rasa NLU YAML the grammar is built from")
    parser.add_argument("--voice", default="en-us", help="espeak-ng voice")
    parser.add_argument("--details", action="store_true", help="include every utterance's transcript")
    parser.add_argument(
        "--confidence",
        action="store_true",
        help="also calibrate the ASR confidence (bridge.speech.calibration; ~140 espeak-ng utterances)",
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    from bridge.speech.asr import AsrConfig
    from bridge.speech.evaluation import evaluate
    from bridge.speech.grammar import Grammar
    from bridge.speech.tts import Voice

    grammar = Grammar.from_nlu(args.nlu)
    voice = Voice(name=args.voice)
    result: dict[str, Any] = {}
    for name, config in (("grammar", AsrConfig()), ("default_lm", AsrConfig(use_grammar=False))):
        figures = evaluate(grammar, config, voice=voice)
        if not args.details:
            figures.pop("utterances")
        result[name] = figures
    if args.confidence:
        from bridge.speech.calibration import calibrate
        from bridge.speech.session import teaching_grammar
        from dialogue.config import DialogueConfig

        result["confidence"] = calibrate(teaching_grammar(args.nlu), DialogueConfig().asr_min_confidence)
    return result
