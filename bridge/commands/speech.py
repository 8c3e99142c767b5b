"""``apprentice speech transcribe FILE.wav...``: recorded speech through the conversation's recogniser."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from bridge.console import CLIError

if TYPE_CHECKING:
    from bridge.speech.asr import Recognizer, Transcript


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("speech", help="speech recognition on recorded files")
    actions = parser.add_subparsers(dest="speech_action", metavar="ACTION", required=True)
    transcribe = actions.add_parser(
        "transcribe", help="transcribe 16 kHz mono WAV files: grammar for commands, Whisper for names"
    )
    transcribe.add_argument("files", nargs="+", type=Path, metavar="FILE.wav")
    transcribe.add_argument("--json", action="store_true", help="one JSON line per file")
    transcribe.add_argument(
        "--grammar-only", action="store_true", help="pocketsphinx's grammar alone (no Whisper)"
    )
    transcribe.set_defaults(func=_transcribe)


def _transcribe(args: argparse.Namespace) -> int:
    from bridge.speech.audio import AudioFormatError

    recognizer = _recognizer(args.grammar_only)
    failed = 0
    for path in args.files:
        try:
            heard = _file(recognizer, path)
        except (OSError, AudioFormatError) as exc:
            sys.stderr.write(f"apprentice speech transcribe: {_reason(path, exc)}\n")
            failed += 1
            continue
        line = {"file": str(path), "text": heard.text, "confidence": heard.confidence, "engine": heard.engine}
        if args.json:
            sys.stdout.write(json.dumps(line, ensure_ascii=False) + "\n")
        else:
            sys.stdout.write(f"{path}\t{heard.confidence:.2f}\t{heard.engine}\t{heard.text}\n")
        sys.stdout.flush()
    return 1 if failed else 0


def _recognizer(grammar_only: bool) -> Recognizer:
    """The recogniser of a spoken conversation: the grammar with Whisper beside it (or the grammar alone)."""
    from bridge.speech.asr import SpeechRecognitionError, SpeechRecognizer
    from bridge.speech.session import open_recognizer, teaching_grammar

    try:
        grammar = teaching_grammar()
        return SpeechRecognizer(grammar) if grammar_only else open_recognizer(grammar)
    except SpeechRecognitionError as exc:
        raise CLIError(f"apprentice speech transcribe: {exc}") from None


def _file(recognizer: Recognizer, path: Path) -> Transcript:
    from bridge.speech.open_vocabulary import transcribe_file

    if not path.is_file():
        raise FileNotFoundError(2, "no such file", str(path))
    return transcribe_file(recognizer, path)


def _reason(path: Path, exc: BaseException) -> str:
    """One line naming the file (a WAV format error already names it)."""
    if isinstance(exc, OSError):
        return f"{path}: {exc.strerror or exc}"
    return str(exc)
