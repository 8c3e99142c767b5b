"""Terminal output shared by the CLI verbs: JSON, tables and progress bars that stay quiet in CI."""

from __future__ import annotations

import json
import os
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any, TextIO, TypeVar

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


PROMPT = "you> "
_CLEAR_LINE = "\r\033[K"


class ChatScreen:
    """The chat's terminal: robot lines, learning progress and the ``you>`` prompt, from any thread.

    Robot lines arrive on their own (``I finished learning the mug.``) while the user is typing, so
    every write first clears the prompt line, then redraws the prompt with what was typed so far:
    the screen never shows ``you> robot> ...`` and always ends with a prompt while input is awaited.
    Off a terminal (a pipe, a test) it writes plain lines and no prompt.
    """

    def __init__(self, stream: TextIO, tty: bool, typed: Callable[[], str] = lambda: "") -> None:
        self.stream = stream
        self.tty = tty
        self.typed = typed  # what the user has typed on the prompt line (readline's buffer)
        self.reading = False  # the prompt is on screen and input is awaited
        self.goodbye = threading.Event()  # the robot said goodbye: the chat ends
        self._bar = False  # a progress bar is drawn on the prompt line
        self._lock = threading.Lock()

    def prompt_shown(self) -> None:
        """Called once the prompt is drawn (readline's pre-input hook)."""
        with self._lock:
            self.reading = True

    def input_done(self) -> None:
        with self._lock:
            self.reading = False

    def say(self, text: str) -> None:
        """A robot line (the Voice protocol of the conversation node)."""
        if text.startswith("Goodbye"):
            self.goodbye.set()
        self.note(f"robot> {text}")

    def note(self, text: str) -> None:
        """A line of the chat itself (commands, start-up), above the prompt."""
        with self._lock:
            self._write_above(text)

    def progress(self, collected: int, total: int) -> None:
        """The learning bar, drawn in place on the prompt line; the prompt comes back when done."""
        if not self.tty:
            return
        width = 30
        filled = width * collected // max(total, 1)
        with self._lock:
            self.stream.write(
                f"{_CLEAR_LINE}  [{'#' * filled}{'.' * (width - filled)}] {collected}/{total} views"
            )
            self._bar = collected < total
            if not self._bar:
                self.stream.write("\n")
                self._redraw()
            self.stream.flush()

    def _write_above(self, text: str) -> None:
        if self.tty:
            self.stream.write(_CLEAR_LINE)
        self.stream.write(text + "\n")
        self._redraw()
        self.stream.flush()

    def _redraw(self) -> None:
        if self.tty and self.reading and not self._bar:
            self.stream.write(PROMPT + self.typed())
