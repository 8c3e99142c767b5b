"""The user's side of a conversation: typed lines (or speech) in on ``speech/in``, ``speech/out`` shown.

The node is the same whether the user types or speaks: an ``UtteranceSource`` yields what was
said (text, source, confidence) and a ``Voice`` renders what the robot says. Learning progress on
``dialogue/state`` is drawn as a bar (views collected / needed) on a terminal.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol, TextIO

from bridge import protocol
from bridge.node import Node, Payload

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Heard:
    text: str
    source: str = "typed"
    confidence: float | None = None


class UtteranceSource(Protocol):
    def utterances(self) -> Iterator[Heard]: ...


class Voice(Protocol):
    def say(self, text: str) -> None: ...


class TypedInput:
    """Lines typed on a text stream; an empty stream (EOF) ends the conversation."""

    def __init__(self, stream: TextIO, prompt: Callable[[], None] | None = None) -> None:
        self.stream = stream
        self.prompt = prompt

    def utterances(self) -> Iterator[Heard]:
        while True:
            if self.prompt:
                self.prompt()
            line = self.stream.readline()
            if not line:
                return
            if line.strip():
                yield Heard(line.strip())


class ConsoleVoice:
    """Prints the robot's lines; ``on_progress`` draws the learning progress."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream

    def say(self, text: str) -> None:
        self.stream.write(f"robot> {text}\n")
        self.stream.flush()

    def progress(self, collected: int, total: int) -> None:
        width = 30
        filled = width * collected // max(total, 1)
        self.stream.write(f"\r  [{'#' * filled}{'.' * (width - filled)}] {collected}/{total} views")
        if collected >= total:
            self.stream.write("\n")
        self.stream.flush()


class ConversationNode(Node):
    """Publishes the user's utterances and renders the robot's; ``finished`` is set at end of input."""

    component = "io"

    def __init__(
        self,
        session: object,
        robot: str,
        *,
        source: UtteranceSource,
        voice: Voice,
        on_progress: Callable[[int, int], None] | None = None,
    ) -> None:
        super().__init__(session, robot)  # type: ignore[arg-type]
        self.source = source
        self.voice = voice
        self.on_progress = on_progress
        self.finished = threading.Event()
        self.replied = threading.Event()

    def setup(self) -> None:
        self._speech_in = self.publisher(protocol.SPEECH_IN)
        self.subscribe(protocol.SPEECH_OUT, self._on_robot)
        if self.on_progress:
            self.subscribe(protocol.DIALOGUE_STATE, self._on_state)

    def start(self) -> None:
        super().start()
        self._spawn("io:input", self._read_input)

    def _read_input(self) -> None:
        for heard in self.source.utterances():
            if self.stopping.is_set():
                break
            message = protocol.SpeechIn(heard.text, heard.source, heard.confidence, stamp=time.time())
            self.replied.clear()
            self._speech_in.put(message.encode())
            self.replied.wait(timeout=60.0)  # the next prompt comes after the robot's answer
        self.finished.set()

    def _on_robot(self, payload: Payload) -> None:
        self.voice.say(protocol.SpeechOut.parse(payload).text)
        self.replied.set()

    def _on_state(self, payload: Payload) -> None:
        state = protocol.DialogueState.parse(payload)
        if state.state == "learning" and state.total and self.on_progress:
            self.on_progress(state.collected, state.total)
