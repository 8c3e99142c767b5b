"""``apprentice dialogue``: draw the dialogue state machine, check scripted-dialogue files."""

from __future__ import annotations

import argparse
import sys


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("dialogue", help="the dialogue manager: state diagram, dialogue-script checks")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)

    graph = actions.add_parser("graph", help="draw the state machine (format from the suffix: png, svg, pdf)")
    graph.add_argument("--out", required=True, help="output file, e.g. dialogue.png")
    shown = graph.add_mutually_exclusive_group()
    shown.add_argument("--conditions", action="store_true", help="write each row's conditions on its arrow")
    shown.add_argument("--no-conditions", action="store_true", help="triggers only on the arrows (default)")
    graph.set_defaults(func=_graph)

    check = actions.add_parser("check", help="validate dialogue-script YAML files (see docs/DIALOGUE.md)")
    check.add_argument("files", nargs="+", metavar="FILE")
    check.add_argument(
        "--simulate",
        action="store_true",
        help="also run them against the in-process simulation (regex NLU, named-scene vision): "
        "checks the dialogue logic only; `apprentice test-dialogues` runs the real components",
    )
    check.set_defaults(func=_check)


def _graph(args: argparse.Namespace) -> int:
    from dialogue.graph import draw

    print(draw(args.out, show_conditions=args.conditions))
    return 0


def _check(args: argparse.Namespace) -> int:
    from bridge.cli import one_line
    from dialogue.checker import format_report, run_scripts
    from dialogue.script import Script, ScriptError, load_scripts
    from dialogue.simulated import simulated_world

    scripts: list[Script] = []
    errors = 0
    for path in args.files:
        try:
            loaded = load_scripts(path)
        except ScriptError as exc:
            errors += 1
            print(f"error: {one_line(str(exc))}", file=sys.stderr)  # YAML errors span lines
            continue
        scripts.extend(loaded)
        print(f"{path}: {len(loaded)} dialogue(s) OK")
    if args.simulate and scripts:
        results = run_scripts(scripts, simulated_world)
        print(format_report(results))
        errors += sum(not r.passed for r in results)
    return 1 if errors else 0
