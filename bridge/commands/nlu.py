"""``apprentice nlu parse|test``: the NLU on stdin lines, or scored on a held-out Rasa NLU file."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bridge.console import print_json, print_table

if TYPE_CHECKING:
    from nlu import NLUBackend
    from nlu.evaluation import Report

BACKENDS = ("rasa", "builtin")


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("nlu", help="parse utterances or score the NLU (intents and object names)")
    actions = parser.add_subparsers(dest="nlu_action", metavar="ACTION", required=True)

    parse = actions.add_parser("parse", help="parse one utterance per stdin line, one JSON object per line")
    _common(parse)
    parse.set_defaults(func=_parse)

    test = actions.add_parser("test", help="accuracy, per-intent P/R/F1, confusion, entity exact-match")
    test.add_argument(
        "file", nargs="?", type=Path, help="Rasa NLU file to score (default corpora/nlu/test.yml)"
    )
    test.add_argument("--folds", type=int, default=5, help="cross-validation folds on nlu.yml (0: skip)")
    _common(test)
    test.set_defaults(func=_test)


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--backend", choices=BACKENDS, default="builtin", help="intent classifier")
    parser.add_argument(
        "--state-dir", type=Path, default=None, help="models and Rasa's HOME (default $APPRENTICE_STATE_DIR)"
    )
    parser.add_argument("--json", action="store_true", help="machine-readable output")


def _backend(args: argparse.Namespace) -> NLUBackend:
    from bridge.paths import state_dir
    from nlu import NLUConfig, create_backend

    return create_backend(NLUConfig(backend=args.backend, state_dir=args.state_dir or state_dir()))


def _parse(args: argparse.Namespace) -> int:
    with _backend(args) as backend:
        for line in sys.stdin:
            result = backend.parse(line.rstrip("\n"))
            if args.json:
                sys.stdout.write(json.dumps(result.to_dict(ranking=False), ensure_ascii=False) + "\n")
            else:
                sys.stdout.write(
                    f"{result.intent}\t{result.confidence:.2f}\t{result.entity or ''}\t{result.text}\n"
                )
            sys.stdout.flush()
    return 0


def _test(args: argparse.Namespace) -> int:
    from nlu import corpus
    from nlu.corpus import CorpusError
    from nlu.evaluation import cross_validation, score_backend

    try:
        held_out = corpus.load(args.file or corpus.TEST_FILE)
        training = corpus.load(corpus.TRAIN_FILE)
    except CorpusError as exc:
        sys.stderr.write(f"apprentice nlu test: {exc}\n")
        return 2
    with _backend(args) as backend:
        out: dict[str, Any] = {"backend": backend.name, "threshold": backend.threshold}
        out["test"] = score_backend(backend, held_out)
        if args.folds >= 2:
            out["cross_validation"] = cross_validation(backend, training, args.folds)
    if args.json:
        print_json({k: v.to_dict() if hasattr(v, "to_dict") else v for k, v in out.items()})
    else:
        _print_report(f"{out['backend']} on {args.file or 'corpora/nlu/test.yml'}", out["test"])
        if "cross_validation" in out:
            _print_report(
                f"{out['backend']} {args.folds}-fold cross-validation on nlu.yml", out["cross_validation"]
            )
    return 0


def _print_report(title: str, report: Report) -> None:
    from rich.console import Console
    from rich.table import Table

    print_table(
        title,
        {
            "examples": report.examples,
            "intent accuracy": round(report.accuracy, 3),
            "entity exact-match": f"{report.entity_exact_match:.3f} on {report.entity_examples}",
        },
    )
    scores = Table(title="per intent")
    for column in ("intent", "precision", "recall", "F1", "support"):
        scores.add_column(column)
    for label, s in report.per_intent.items():
        scores.add_row(label, f"{s.precision:.2f}", f"{s.recall:.2f}", f"{s.f1:.2f}", str(s.support))
    confusion = Table(title="confusion (rows: gold, columns: predicted, numbered as the rows)")
    confusion.add_column("")
    for number in range(1, len(report.labels) + 1):
        confusion.add_column(str(number), justify="right")
    for number, (label, row) in enumerate(zip(report.labels, report.confusion, strict=True), start=1):
        confusion.add_row(f"{number} {label}", *(str(n) if n else "." for n in row))
    console = Console()
    console.print(scores)
    console.print(confusion)
    for error in report.errors:
        console.print(
            f"  {error['text']!r}: {error['intent']}/{error['entity']}"
            f" -> {error['predicted']}/{error['got']}",
            markup=False,
        )
