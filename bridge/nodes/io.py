"""The user's side of a conversation: typed lines (or speech) in on ``speech/in``, ``speech/out`` shown.

The node is the same whether the user types or speaks: an ``UtteranceSource`` yields what was
said (text, source, confidence) and a ``Voice`` renders what the robot says. Learning progress on
``dialogue/state`` is drawn as a bar (views collected / needed) on a terminal.

A source that hears speech also learns the names the memory knows (``LearnsLabels``): the node asks
``memory/labels`` when it starts and again after every dialogue state change that is not a learning
progress step (a name learned, forgotten or merged), and hands the labels and their aliases to the
source, so the recogniser favours a name as soon as the robot has learned it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Protocol, TextIO, runtime_checkable

from bridge import protocol
from bridge.node import Node, Payload, RemoteError, RequestTimeout, call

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


@runtime_checkable
class LearnsLabels(Protocol):
    """A source whose recogniser should favour the names the memory knows (speech)."""

    def learn_labels(self, labels: Iterable[str]) -> None: ...


LABELS_TIMEOUT_S = 2.0  # memory/labels answers from a table in memory; none when no memory node runs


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
        self._labels_wanted = threading.Event()
        self.labels_learned = 0  # memory/labels answers handed to the source (tests watch it)

    def setup(self) -> None:
        self._speech_in = self.publisher(protocol.SPEECH_IN)
        self.subscribe(protocol.SPEECH_OUT, self._on_robot)
        if self.on_progress or isinstance(self.source, LearnsLabels):
            self.subscribe(protocol.DIALOGUE_STATE, self._on_state)

    def start(self) -> None:
        super().start()
        if isinstance(self.source, LearnsLabels):
            self._labels_wanted.set()
            self._spawn("io:labels", self._learn_labels)
        self._spawn("io:input", self._read_input)

    def _learn_labels(self) -> None:
        """Hands the memory's labels to the source whenever a state change asks for them."""
        assert isinstance(self.source, LearnsLabels)
        while not self.stopping.is_set():
            if not self._labels_wanted.wait(timeout=0.2):
                continue
            self._labels_wanted.clear()
            try:
                request = protocol.LabelsRequest()
                reply = call(self.session, self.robot, request, protocol.LabelsReply, LABELS_TIMEOUT_S)
            except (RequestTimeout, RemoteError) as exc:
                log.debug("io: no labels from memory: %s", exc)
                continue
            names = [name for info in reply.labels for name in (info.label, *info.aliases)]
            self.source.learn_labels(names)
            self.labels_learned += 1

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
        if state.state != state.previous or state.state != "learning":
            self._labels_wanted.set()  # not a progress step: the memory's labels may have changed
