"""``apprentice bench NAME``: speed measurements (never timed tests); NAME from bridge.benchmarks."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
from types import ModuleType

from bridge import benchmarks
from bridge.console import print_json, print_table


def _benchmarks() -> dict[str, ModuleType]:
    """The modules of bridge.benchmarks that define a benchmark (``NAME``); the others are helpers."""
    found = {}
    for info in sorted(pkgutil.iter_modules(benchmarks.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{benchmarks.__name__}.{info.name}")
        if hasattr(module, "NAME"):
            found[module.NAME] = module
    return found


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("bench", help="run a benchmark and print its figures")
    names = parser.add_subparsers(dest="benchmark", metavar="NAME", required=True)
    modules = _benchmarks()
    for name, module in modules.items():
        sub = names.add_parser(name, help=module.HELP)
        sub.add_argument("--json", action="store_true", help="print one JSON object")
        module.add_arguments(sub)
        sub.set_defaults(func=lambda args, m=module: _run(m, args))
    every = names.add_parser("all", help="run every benchmark with its defaults")
    every.add_argument("--json", action="store_true", help="print one JSON object")
    every.set_defaults(func=lambda args: _run_all(modules, args.json))


def _run(module: ModuleType, args: argparse.Namespace) -> int:
    result = module.run(args)
    if args.json:
        print_json(result)
    else:
        print_table(f"bench {module.NAME}", result)
    return 0


def _run_all(modules: dict[str, ModuleType], as_json: bool) -> int:
    results = {}
    for name, module in modules.items():
        parser = argparse.ArgumentParser()
        module.add_arguments(parser)
        results[name] = module.run(parser.parse_args([]))
        if not as_json:
            print_table(f"bench {name}", results[name])
    if as_json:
        print_json(results)
    return 0
