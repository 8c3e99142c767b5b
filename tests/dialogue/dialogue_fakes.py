"""Fake ports for the dialogue tests: every answer is set by the test, every call is recorded."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

from dialogue.clock import ManualClock
from dialogue.config import DialogueConfig
from dialogue.machine import DialogueManager
from dialogue.ports import (
    CollectRequest,
    CollectResult,
    CollectStatus,
    Intent,
    KnownLabel,
    MemoryAnswer,
    PortError,
    Ports,
    Scene,
    SceneObject,
    Understood,
    ViewsProgress,
)
from dialogue.similarity import TableSimilarity
from dialogue.simulated import RecordingListener, RecordingSpeech


@dataclass
class FakeUnderstanding:
    results: dict[str, Understood] = field(default_factory=dict)
    fail: bool = False

    def parse(self, text: str) -> Understood:
        if self.fail:
            raise PortError("nlu", "down")
        return self.results.get(text, Understood(Intent.OUT_OF_SCOPE, 0.2))


@dataclass
class FakePerception:
    scene_now: Scene = field(default_factory=lambda: Scene((SceneObject("o1"),)))
    requests: list[CollectRequest] = field(default_factory=list)
    cancelled: list[int] = field(default_factory=list)
    fail: bool = False

    def scene(self) -> Scene:
        if self.fail:
            raise PortError("vision", "down")
        return self.scene_now

    def start_collect(self, request: CollectRequest) -> None:
        if self.fail:
            raise PortError("vision", "down")
        self.requests.append(request)

    def cancel_collect(self, request_id: int) -> None:
        self.cancelled.append(request_id)


@dataclass
class FakeMemory:
    known: dict[str, list[object]] = field(default_factory=dict)
    aliases: dict[str, str] = field(default_factory=dict)
    answer: MemoryAnswer = field(default_factory=lambda: MemoryAnswer(None, 0.0))
    recognised_with: list[object] = field(default_factory=list)
    fail: bool = False

    def _check(self) -> None:
        if self.fail:
            raise PortError("memory", "down")

    def learn(self, label: str, views: Sequence[object]) -> None:
        self._check()
        self.known.setdefault(label, []).extend(views)

    def recognize(self, views: object) -> MemoryAnswer:
        self._check()
        self.recognised_with.append(views)
        return self.answer

    def forget(self, label: str) -> bool:
        self._check()
        return self.known.pop(label, None) is not None

    def labels(self) -> list[KnownLabel]:
        self._check()
        return [
            KnownLabel(k, tuple(a for a, t in self.aliases.items() if t == k), len(v))
            for k, v in sorted(self.known.items())
        ]

    def alias(self, alias: str, label: str) -> None:
        self._check()
        self.aliases[alias] = label


SIMILAR = TableSimilarity({("cup", "mug"): 0.71, ("laundry detergent", "shampoo"): 0.56})


@dataclass
class Rig:
    """A manager wired to fakes, with helpers to speak and to answer its requests."""

    understanding: FakeUnderstanding = field(default_factory=FakeUnderstanding)
    perception: FakePerception = field(default_factory=FakePerception)
    memory: FakeMemory = field(default_factory=FakeMemory)
    speech: RecordingSpeech = field(default_factory=RecordingSpeech)
    states: RecordingListener = field(default_factory=RecordingListener)
    clock: ManualClock = field(default_factory=ManualClock)
    config: DialogueConfig = field(default_factory=DialogueConfig)
    manager: DialogueManager = field(init=False)

    def __post_init__(self) -> None:
        ports = Ports(self.understanding, self.perception, self.memory, self.speech, self.states, SIMILAR)
        self.manager = DialogueManager(ports, self.config, clock=self.clock)

    @property
    def state(self) -> str:
        return self.manager.state

    def user(self, intent: str, entity: str | None = None, text: str = "...") -> list[str]:
        return self.manager.on_user_utterance(text, understood=Understood(Intent(intent), 1.0, entity))

    @property
    def request(self) -> CollectRequest:
        return self.perception.requests[-1]

    def views(self, status: CollectStatus = CollectStatus.COMPLETE, count: int | None = None) -> list[str]:
        start = len(self.speech.said)
        request = self.request
        n = request.n_views if count is None else count
        self.manager.on_views_collected(
            CollectResult(request.request_id, status, f"views#{request.request_id}", n)
        )
        return self.speech.said[start:]

    def progress(self, collected: int) -> None:
        self.manager.on_views_progress(
            ViewsProgress(self.request.request_id, collected, self.request.n_views)
        )

    def advance(self, seconds: float) -> list[str]:
        start = len(self.speech.said)
        self.clock.advance(seconds)
        self.manager.tick()
        return self.speech.said[start:]

    def teach(self, *labels: str) -> None:
        for label in labels:
            self.memory.known[label] = [f"taught:{label}"]
