"""Terminal output shared by the CLI verbs: JSON, tables and progress bars that stay quiet in CI."""

from __future__ import annotations

import json
import os
import sys
from collections.abc import Iterable, Iterator, Mapping
from typing import Any, TypeVar

from rich.console import Console
from rich.progress import Progress
from rich.table import Table

T = TypeVar("T")
console = Console(stderr=True)


class CLIError(Exception):
    """A failure the user can act on: ``apprentice`` prints it as one line and exits with ``code``."""

    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


def interactive() -> bool:
    """True on a terminal outside CI: the only place progress bars are drawn."""
    return sys.stderr.isatty() and not os.environ.get("CI")


def print_json(obj: Any) -> None:
    sys.stdout.write(json.dumps(obj, indent=2, default=_jsonable) + "\n")


def print_table(title: str, rows: Mapping[str, Any]) -> None:
    table = Table(title=title)
    table.add_column("key")
    table.add_column("value")
    for key, value in rows.items():
        table.add_row(str(key), json.dumps(value, default=_jsonable) if not isinstance(value, str) else value)
    Console().print(table)


def progress(items: Iterable[T], description: str, total: int | None = None) -> Iterator[T]:
    """Iterate with a progress bar on a terminal, silently otherwise."""
    if not interactive():
        yield from items
        return
    with Progress(console=console, transient=True) as bar:
        yield from bar.track(items, description=description, total=total)


def _jsonable(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if hasattr(obj, "__fspath__"):
        return os.fspath(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
