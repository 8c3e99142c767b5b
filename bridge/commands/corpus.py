"""``apprentice corpus list | generate | show``: the synthetic tabletop corpus (vision.synthetic)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from bridge.console import print_json, print_table, progress


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("corpus", help="list, generate or preview the synthetic object corpus")
    sub = parser.add_subparsers(dest="corpus_command", metavar="COMMAND", required=True)

    listing = sub.add_parser("list", help="categories, instances and sessions (main and base sets)")
    listing.add_argument("--json", action="store_true", help="print one JSON object")
    listing.set_defaults(func=_list)

    gen = sub.add_parser("generate", help="render showings to a directory (current ones are reused)")
    gen.add_argument("--out", type=Path, required=True, help="output directory")
    gen.add_argument("--base", action="store_true", help="the backbone-training base categories instead")
    gen.add_argument("--categories", default="", help="comma-separated category ids (default: all)")
    gen.add_argument("--sessions", default="", help="comma-separated session ids (default: all)")
    gen.add_argument("--frames", type=_positive, default=30, help="frames per showing (default 30)")
    gen.add_argument("--seed", type=int, default=0)
    gen.add_argument("--json", action="store_true", help="print the summary as JSON")
    gen.set_defaults(func=_generate)

    show = sub.add_parser("show", help="write a PNG contact sheet of a category's renders")
    show.add_argument("category")
    show.add_argument("--out", type=Path, default=None, help="PNG path (default CATEGORY.png)")
    show.add_argument("--session", type=int, default=1)
    show.add_argument("--frames", type=_positive, default=30, help="frames per showing (default 30)")
    show.add_argument("--seed", type=int, default=0)
    show.set_defaults(func=_show)


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _ids(text: str) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()]


def _list(args: argparse.Namespace) -> int:
    from vision.synthetic import load_catalog, session_ids

    catalog = load_catalog()
    sessions = session_ids(catalog)

    def entry(cid: str) -> dict[str, Any]:
        cat = catalog.category(cid)
        return {"id": cid, "instances": [i.id for i in cat.instances], "sessions": sessions}

    doc = {
        "categories": [entry(c) for c in catalog.ids()],
        "base_categories": [entry(c) for c in catalog.ids(base=True)],
    }
    if args.json:
        print_json(doc)
    else:
        for title, key in (("main categories", "categories"), ("base categories", "base_categories")):
            rows = {str(e["id"]): f"{len(e['instances'])} instances" for e in doc[key]}
            print_table(title, rows)
    return 0


def _generate(args: argparse.Namespace) -> int:
    from vision.synthetic import CatalogError, load_catalog
    from vision.synthetic.corpus import CorpusPlan, generate

    try:
        sessions = tuple(int(s) for s in _ids(args.sessions))
    except ValueError:
        print(f"error: --sessions must be comma-separated numbers, got {args.sessions!r}", file=sys.stderr)
        return 2
    plan = CorpusPlan(tuple(_ids(args.categories)), args.base, sessions, args.frames, args.seed)
    try:
        keys = plan.showings(load_catalog())
        bar = iter(progress(keys, "rendering showings", total=len(keys)))
        summary = generate(args.out, plan, on_showing=lambda _key, _reused: _advance(bar))
        for _ in bar:  # close the progress bar
            pass
    except CatalogError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    summary_doc = {"out": str(args.out), **summary}
    if args.json:
        print_json(summary_doc)
    else:
        print_table("corpus generate", summary_doc)
    return 0


def _advance(bar: Iterator[object]) -> None:
    next(bar, None)


def _show(args: argparse.Namespace) -> int:
    from vision.synthetic import CatalogError, load_catalog
    from vision.synthetic.scene import load_session

    try:  # check before importing the renderer (Open3D takes seconds to import)
        catalog = load_catalog()
        category = catalog.category(args.category)
        load_session(catalog, args.session)
    except CatalogError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from PIL import Image

    from vision.synthetic import render_showing
    from vision.synthetic.preview import contact_sheet

    frames = []
    for inst in category.instances:
        showing = render_showing(args.category, inst.id, args.session, args.frames, args.seed)
        holding = [f for f in showing if f.metadata["hand"]] or showing
        frames += [showing[0], holding[len(holding) // 2]]
    out = args.out or Path(f"{args.category}.png")
    Image.fromarray(contact_sheet(frames)).save(out)
    print(out)
    return 0
