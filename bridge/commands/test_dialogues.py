"""``apprentice test-dialogues PATH...``: run scripted dialogues against the real components.

Real NLU (unless a turn forces its result), real vision on the named scene, the real learner with
a fresh memory per dialogue; prints expected vs actual for each failure and a closing line
``N passed, N failed``; exits 1 on any failure.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bridge.commands.serve import add_service_arguments, service_config
from bridge.console import CLIError


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("test-dialogues", help="run scripted dialogues against the real components")
    parser.add_argument("paths", nargs="+", type=Path, metavar="PATH", help="dialogue YAML files or folders")
    parser.add_argument("-k", dest="select", help="only dialogues whose name contains this text")
    parser.add_argument("--json", action="store_true", help="print one JSON object with every result")
    add_service_arguments(parser, scene=False, memory=False)
    parser.set_defaults(func=_run, nlu="builtin")


def script_files(paths: list[Path]) -> list[Path]:
    files: list[Path] = []
    for path in paths:
        files.extend(sorted([*path.glob("*.yml"), *path.glob("*.yaml")]) if path.is_dir() else [path])
    return files


def _run(args: argparse.Namespace) -> int:
    from bridge.world import RobotService, robot_factory
    from dialogue.checker import format_report, run_scripts
    from dialogue.script import ScriptError, load_scripts
    from dialogue.similarity import EmbeddingSimilarity

    try:
        scripts = [s for f in script_files(args.paths) for s in load_scripts(f)]
    except (OSError, ScriptError) as exc:
        raise CLIError(str(exc), 2) from None
    if args.select:
        scripts = [s for s in scripts if args.select.lower() in s.name.lower()]
    if not scripts:
        print("no dialogues found", file=sys.stderr)
        return 2
    service = RobotService(service_config(args))
    try:
        results = run_scripts(scripts, robot_factory(service, EmbeddingSimilarity()))
    finally:
        service.close()
    if args.json:
        print(json.dumps([_as_json(r) for r in results], indent=2))
    else:
        print(format_report(results))
    return 0 if all(r.passed for r in results) else 1


def _as_json(result: object) -> dict[str, object]:
    from dialogue.checker import ScriptResult

    assert isinstance(result, ScriptResult)
    return {
        "name": result.script.name,
        "path": result.script.path,
        "passed": result.passed,
        "duration_s": round(result.duration_s, 3),
        "problems": result.problems,
        "lines": [
            {"speaker": line.speaker, "expected": line.expected, "actual": line.actual, "ok": line.ok}
            for line in result.lines
        ],
    }
