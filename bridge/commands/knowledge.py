"""``apprentice knowledge``: list, forget, alias, rename, merge, export and import learned objects."""

from __future__ import annotations

import argparse
import datetime
import sys
from pathlib import Path
from typing import Any


def default_memory() -> Path:
    """The memory every verb uses: ``$APPRENTICE_STATE_DIR/memory.sqlite`` (``.state/`` by default)."""
    from bridge.paths import memory_path

    return memory_path()


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("knowledge", help="inspect and edit the perceptual memory (learned objects)")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)

    def action(name: str, help_text: str, *arguments: tuple[str, str]) -> None:
        sub = actions.add_parser(name, help=help_text)
        for argument, argument_help in arguments:
            sub.add_argument(argument, help=argument_help)
        sub.add_argument(
            "--memory",
            type=Path,
            default=None,
            help="memory file (default $APPRENTICE_STATE_DIR/memory.sqlite)",
        )
        sub.add_argument("--json", action="store_true", help="print one JSON object")
        sub.set_defaults(func=_handle)

    action("list", "list learned labels with aliases and sizes")
    action("forget", "forget a label and everything learned about it", ("label", "label or alias"))
    action(
        "alias", "make ALIAS another name of LABEL", ("alias", "the new name"), ("label", "existing label")
    )
    action(
        "rename",
        "give LABEL a new name (the old one stays an alias)",
        ("label", "label"),
        ("new", "new name"),
    )
    action(
        "merge", "fold SOURCE into TARGET (synonyms learned apart)", ("source", "label"), ("target", "label")
    )
    action("export", "write all knowledge to a portable .npz file", ("file", "output file"))
    action("import", "add the knowledge of an exported file (existing labels are merged)", ("file", "input"))


def _handle(args: argparse.Namespace) -> int:
    from gwr.learner import LabelConflictError, UnknownLabelError
    from gwr.memory import MemoryNotFoundError, PerceptualMemory, PerceptualMemoryError

    path = args.memory or default_memory()
    try:
        if args.action == "list" and not path.exists():
            return _emit(args, {"memory": str(path), "backbone": None, "labels": []}, f"no memory at {path}")
        with PerceptualMemory(path, create=args.action == "import") as memory:
            result = _apply(memory, args)
    except (MemoryNotFoundError, PerceptualMemoryError, UnknownLabelError, LabelConflictError) as error:
        message = str(error.args[0]) if isinstance(error, LookupError) and error.args else str(error)
        if args.json:
            _print_json({"ok": False, "error": message})
        else:
            print(f"apprentice knowledge {args.action}: {message}", file=sys.stderr)
        return 1
    except FileNotFoundError as error:
        print(f"apprentice knowledge {args.action}: no such file: {error.filename}", file=sys.stderr)
        return 1
    return _emit(args, result, _describe(args, result))


def _apply(memory: Any, args: argparse.Namespace) -> dict[str, Any]:
    action = args.action
    if action == "list":
        labels = [
            {
                "label": s.label,
                "aliases": list(s.aliases),
                "nodes": s.nodes,
                "views": s.views,
                "episodes": s.episodes,
                "version": s.version,
                "updated": datetime.datetime.fromtimestamp(s.updated, datetime.UTC).isoformat(
                    timespec="seconds"
                ),
            }
            for s in memory.labels()
        ]
        return {"memory": str(memory.path), "backbone": memory.backbone, "dim": memory.dim, "labels": labels}
    if action == "forget":
        return {"ok": True, "forgotten": memory.forget(args.label)}
    if action == "alias":
        return {"ok": True, "alias": args.alias, "label": memory.alias(args.alias, args.label)}
    if action == "rename":
        old = memory.learner.resolve(args.label)
        return {"ok": True, "renamed": old, "label": memory.rename(args.label, args.new)}
    if action == "merge":
        return _merge(memory, args.source, args.target)
    if action == "export":
        return {"ok": True, "file": str(args.file), "labels": memory.export(args.file)}
    return _import(memory, args.file)


def _sizes(memory: Any) -> dict[str, Any]:
    return {s.label: s for s in memory.labels()}


def _merge(memory: Any, source: str, target: str) -> dict[str, Any]:
    """Fold ``source`` into ``target`` and say what moved: the views, showings and names."""
    before = _sizes(memory)
    source_key, target_key = memory.learner.resolve(source), memory.learner.resolve(target)
    label = memory.merge(source, target)
    moved, after = before[source_key], _sizes(memory)[label]
    return {
        "ok": True,
        "merged": source_key,
        "into": target_key,
        "label": label,
        "views_moved": moved.views,
        "showings_moved": moved.episodes,
        "views": after.views,
        "showings": after.episodes,
        "aliases": list(after.aliases),
    }


def _import(memory: Any, file: Path) -> dict[str, Any]:
    """Import an export; what each label gained, and what was skipped as already held."""
    before = _sizes(memory)
    report = memory.import_report(file)
    after = _sizes(memory)
    gained = {
        label: after[label].views - (before[label].views if label in before else 0)
        for label in report.imported
    }
    new = [label for label in report.imported if label not in before]
    return {"ok": True, "file": str(file), "imported": report.imported, "new": new,
            "views_added": gained, "skipped": report.skipped}  # fmt: skip


def _describe(args: argparse.Namespace, result: dict[str, Any]) -> str:
    action = args.action
    if action == "list":
        if not result["labels"]:
            return f"no learned objects in {result['memory']}"
        lines = [
            f"{len(result['labels'])} learned object(s) in {result['memory']} (backbone {result['backbone']})"
        ]
        for item in result["labels"]:
            aliases = f" (also: {', '.join(item['aliases'])})" if item["aliases"] else ""
            lines.append(
                f"  {item['label']}{aliases}: {item['nodes']} nodes from {item['views']} views"
                f" in {item['episodes']} showing(s), updated {item['updated']}"
            )
        return "\n".join(lines)
    if action == "forget":
        return f"forgot {result['forgotten']!r}"
    if action == "alias":
        return f"{result['alias']!r} now also names {result['label']!r}"
    if action == "rename":
        return f"renamed {result['renamed']!r} to {result['label']!r} (the old name stays an alias)"
    if action == "merge":
        return (
            f"merged {result['merged']!r} into {result['into']!r}: {result['views_moved']} views from "
            f"{result['showings_moved']} showing(s) moved; {result['label']!r} now has {result['views']} "
            f"views from {result['showings']} showing(s), also named {', '.join(result['aliases']) or '-'}"
        )
    if action == "export":
        return f"exported {result['labels']} label(s) to {result['file']}"
    return _describe_import(result)


def _describe_import(result: dict[str, Any]) -> str:
    parts = [
        f"{label} (+{result['views_added'][label]} views{', new' if label in result['new'] else ''})"
        for label in result["imported"]
    ]
    text = f"imported from {result['file']}: {', '.join(parts) or 'nothing'}"
    if result["skipped"]:
        text += f"; already known, not added again: {', '.join(result['skipped'])}"
    return text


def _emit(args: argparse.Namespace, result: dict[str, Any], text: str) -> int:
    if args.json:
        _print_json(result)
    else:
        print(text)
    return 0


def _print_json(obj: Any) -> None:
    from bridge.console import print_json

    print_json(obj)
