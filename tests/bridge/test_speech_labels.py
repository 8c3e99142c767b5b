"""Names the memory learns reach the speech recogniser: the io node asks memory/labels at start and
after each dialogue state change, and hands them (aliases included) to a source that learns labels."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable, Iterator

from bridge import protocol
from bridge.node import Node, Payload, wait_alive
from bridge.nodes.io import ConversationNode, Heard, LearnsLabels
from bridge.speech.open_vocabulary import OpenVocabularyRecognizer
from bridge.speech.session import SpokenInput
from bridge.world import open_loopback_pair

ROBOT = "labels"


class FakeMemory(Node):
    """Answers memory/labels with whatever the test put in ``labels``."""

    component = "memory"

    def __init__(self, session: object, robot: str) -> None:
        super().__init__(session, robot)  # type: ignore[arg-type]
        self.labels: list[protocol.LabelInfo] = []

    def setup(self) -> None:
        self.serve(protocol.MEMORY_LABELS, self._labels)

    def _labels(self, payload: Payload) -> protocol.LabelsReply:
        return protocol.LabelsReply(tuple(self.labels))


class ListeningSource:
    """Says nothing until told to stop; records the labels it was taught."""

    def __init__(self) -> None:
        self.learned: list[list[str]] = []
        self.done = threading.Event()

    def utterances(self) -> Iterator[Heard]:
        self.done.wait(timeout=30)
        return iter(())

    def learn_labels(self, labels: Iterable[str]) -> None:
        self.learned.append(list(labels))


class TypedSource:
    def __init__(self) -> None:
        self.done = threading.Event()

    def utterances(self) -> Iterator[Heard]:
        self.done.wait(timeout=30)
        return iter(())


class Silent:
    def say(self, text: str) -> None:
        pass


def _until(condition: object, timeout: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if callable(condition) and condition():
            return True
        time.sleep(0.05)
    return False


def test_learned_labels_reach_a_listening_source() -> None:
    source = ListeningSource()
    with open_loopback_pair() as (server, client):
        memory = FakeMemory(server, ROBOT)
        memory.labels = [protocol.LabelInfo("mug", ("cup",), 3, 30)]
        memory.start()
        assert wait_alive(client, ROBOT, "memory", timeout=20)
        user = ConversationNode(client, ROBOT, source=source, voice=Silent())
        user.start()
        try:
            assert _until(lambda: source.learned), "no labels at start"
            assert source.learned[0] == ["mug", "cup"]
            memory.labels = [*memory.labels, protocol.LabelInfo("spirit level", (), 2, 30)]
            state = server.declare_publisher(protocol.key(ROBOT, protocol.DIALOGUE_STATE))
            progress = protocol.DialogueState("learning", "learning", "progress", "spirit level", 5, 30)
            state.put(progress.encode())  # a progress step asks nothing
            done = protocol.DialogueState("idle", "learning", "learned", "spirit level")
            state.put(done.encode())
            assert _until(lambda: source.learned[-1] == ["mug", "cup", "spirit level"]), source.learned
            state.undeclare()
        finally:
            source.done.set()
            user.close()
            memory.close()


def test_a_typed_source_asks_no_labels() -> None:
    assert not isinstance(TypedSource(), LearnsLabels)
    assert isinstance(ListeningSource(), LearnsLabels)
    assert isinstance(SpokenInput(None, None), LearnsLabels)  # type: ignore[arg-type]


def test_learned_labels_become_whisper_hotwords_latest_last() -> None:
    recognizer = OpenVocabularyRecognizer.__new__(OpenVocabularyRecognizer)
    recognizer.labels = ("mug", "banana", "cup")
    SpokenInput(None, recognizer).learn_labels(["Spirit_Level", "mug", "  "])  # type: ignore[arg-type]
    assert recognizer.labels == ("banana", "cup", "spirit level", "mug")


def test_spoken_chat_passes_learned_labels_to_its_recogniser() -> None:
    import threading

    from bridge.commands.chat import UntilGoodbye

    learned: list[list[str]] = []

    class Hearing:
        def utterances(self):  # type: ignore[no-untyped-def]
            return iter(())

        def learn_labels(self, labels):  # type: ignore[no-untyped-def]
            learned.append(list(labels))

    source = UntilGoodbye(Hearing(), threading.Event())
    assert isinstance(source, LearnsLabels)
    source.learn_labels(["mug", "spirit level"])
    assert learned == [["mug", "spirit level"]]
