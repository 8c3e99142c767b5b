"""The ``apprentice`` command line: discovers its verbs in bridge.commands.

``main`` is the one error boundary of every verb: a failure the user can act on (a typed error of
the project, a missing or unreadable file, a Zenoh port already taken) is one line on stderr and a
non-zero exit; anything else is reported the same way as an internal error, its traceback shown only
with ``-vv``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import re
import sqlite3
import sys
import traceback
from collections.abc import Sequence
from typing import NoReturn

from bridge import commands
from bridge.console import CLIError

PROJECT_PACKAGES = ("bridge", "dialogue", "nlu", "vision", "gwr")
EXIT_ERROR = 1
EXIT_INTERRUPTED = 130
_RUST_LOCATION = re.compile(r"\s+at /\S+\.rs:\d+\.?")


class OneLineParser(argparse.ArgumentParser):
    """A usage error is one line too (argparse prints the whole usage first); subparsers inherit it."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="apprentice",
        description="A robot assistant that learns household objects from the people it talks to.",
    )
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "register"):  # the others are helpers of a verb
            module.register(verbs)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    # transformers draws a tqdm "Loading weights" bar when the word-embedding model loads, in the
    # middle of a chat; the variable is read when huggingface_hub is imported, so it is set first.
    os.environ.setdefault("HF_HUB_DISABLE_PROGRESS_BARS", "1")
    try:
        parser = build_parser()
    except Exception as error:  # a verb's module that fails to import: still one line
        print(f"apprentice: {describe(error)}", file=sys.stderr)
        return EXIT_ERROR
    args = parser.parse_args(argv)
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"apprentice {args.verb}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except CLIError as error:
        print(f"apprentice {args.verb}: {one_line(str(error))}", file=sys.stderr)
        return error.code
    except Exception as error:  # the boundary: every other failure is still one line
        print(f"apprentice {args.verb}: {describe(error)}", file=sys.stderr)
        if args.verbose >= 2:
            traceback.print_exc()
        return EXIT_ERROR


def describe(error: BaseException) -> str:
    """The one line a user reads for ``error``: the message of an expected failure, or the type and
    message of an unexpected one marked as internal."""
    if isinstance(error, OSError) and error.filename is not None:
        return one_line(f"{error.filename}: {error.strerror or error}")
    if _expected(error):
        return one_line(str(error) or type(error).__name__)
    return one_line(f"internal error: {type(error).__name__}: {error} (-vv shows the traceback)")


def _expected(error: BaseException) -> bool:
    """A typed error of the project, an OS error, a broken database or a Zenoh error (a port in use)."""
    if isinstance(error, OSError | sqlite3.DatabaseError):
        return True
    module = type(error).__module__.split(".")[0]
    return module in PROJECT_PACKAGES or module == "zenoh"


def one_line(text: str) -> str:
    """Collapse a message to one line; Zenoh's Rust source locations are dropped."""
    return " ".join(_RUST_LOCATION.sub("", text).split())


if __name__ == "__main__":
    sys.exit(main())
