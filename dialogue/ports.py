"""The ports through which the dialogue manager reaches the rest of the robot.

The manager is a plain library: it never knows whether NLU, vision or the learner run in this process or
behind Zenoh. Each port is a small ``typing.Protocol``; the bridge implements them over the network and the
tests implement them in process. The dataclasses here are the only things that cross a port.

Long operations are asynchronous: ``Perception.start_collect`` returns at once and the perception side later
calls the manager's ``on_views_progress`` / ``on_views_collected`` (see docs/DIALOGUE.md). Short operations
(parse, recognize, learn, forget, list) are blocking calls that either answer or raise ``PortError``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol


class Intent(StrEnum):
    """The intents the NLU module distinguishes (the paper's four, plus what users also say)."""

    RECOGNIZE = "recognize"
    REQUEST_LEARN = "request_learn"
    CONFIRM = "confirm"
    REJECT = "reject"
    FORGET = "forget"
    FORGET_ALL = "forget_all"
    LIST_KNOWN = "list_known"
    GREET = "greet"
    GOODBYE = "goodbye"
    THANKS = "thanks"
    CANCEL = "cancel"
    HELP = "help"
    OUT_OF_SCOPE = "out_of_scope"

    @classmethod
    def parse(cls, name: str) -> Intent:
        """Any unknown name (including Rasa's ``nlu_fallback``) means the input was out of scope."""
        try:
            return cls(name.strip().lower())
        except (ValueError, AttributeError):
            return cls.OUT_OF_SCOPE


class PortError(RuntimeError):
    """A component could not answer (down, timed out, refused). ``component`` names it for the user."""

    def __init__(self, component: str, message: str) -> None:
        super().__init__(f"{component}: {message}")
        self.component = component


@dataclass(frozen=True)
class Understood:
    """What the NLU made of one utterance."""

    intent: Intent
    confidence: float = 1.0
    entity: str | None = None


@dataclass(frozen=True)
class SceneObject:
    """One object candidate on the table; ``moving`` when the user is moving or holding it."""

    object_id: str
    moving: bool = False


@dataclass(frozen=True)
class Scene:
    """What is in front of the robot right now."""

    objects: tuple[SceneObject, ...] = ()

    @property
    def focus(self) -> SceneObject | None:
        """The object the user means: the only one, or the only one being moved; None when ambiguous."""
        if len(self.objects) == 1:
            return self.objects[0]
        moving = [o for o in self.objects if o.moving]
        return moving[0] if len(moving) == 1 else None


class CollectPurpose(StrEnum):
    RECOGNISE = "recognise"
    LEARN = "learn"


class CollectStatus(StrEnum):
    """How a view collection ended. Anything but COMPLETE may still carry the views gathered so far."""

    COMPLETE = "complete"
    LOST = "lost"  # the tracked object disappeared (taken away, occluded too long)
    TIMEOUT = "timeout"  # the perception side gave up waiting for enough accepted views
    NO_OBJECT = "no_object"  # nothing to collect from
    AMBIGUOUS = "ambiguous"  # several objects and none is being moved
    FAILED = "failed"  # any other error, explained in ``message``


@dataclass(frozen=True)
class CollectRequest:
    """Ask perception for ``n_views`` accepted views of the focus object within ``timeout_s``."""

    request_id: int
    purpose: CollectPurpose
    n_views: int
    timeout_s: float
    object_id: str | None = None


@dataclass(frozen=True)
class ViewsProgress:
    request_id: int
    collected: int
    total: int


@dataclass(frozen=True)
class CollectResult:
    """The end of one collection. ``views`` is an opaque handle only the memory port understands."""

    request_id: int
    status: CollectStatus
    views: object | None = None
    count: int = 0
    message: str = ""


@dataclass(frozen=True)
class MemoryAnswer:
    """The learner's answer; ``label`` None means the open-set answer *unknown*."""

    label: str | None
    confidence: float = 0.0


@dataclass(frozen=True)
class KnownLabel:
    label: str
    aliases: tuple[str, ...] = ()
    views: int = 0


@dataclass(frozen=True)
class StateChange:
    """Published on ``dialogue/state`` at every state change (and on learning progress)."""

    state: str
    previous: str
    trigger: str
    label: str | None = None
    collected: int = 0
    total: int = 0
    stamp: float = 0.0
    details: dict[str, str] = field(default_factory=dict)  # extras, e.g. the recognition's confidence


class Understanding(Protocol):
    def parse(self, text: str) -> Understood: ...


class Perception(Protocol):
    def scene(self) -> Scene: ...

    def start_collect(self, request: CollectRequest) -> None:
        """Begin collecting; report through the manager's ``on_views_progress``/``on_views_collected``."""
        ...

    def cancel_collect(self, request_id: int) -> None: ...


class Memory(Protocol):
    def learn(self, label: str, views: Sequence[object]) -> None:
        """Learn ``label`` from the given view handles (one or more partial collections)."""
        ...

    def recognize(self, views: object) -> MemoryAnswer: ...

    def forget(self, label: str) -> bool: ...

    def labels(self) -> list[KnownLabel]: ...

    def alias(self, alias: str, label: str) -> None:
        """Record that ``alias`` names the same object as the known ``label``."""
        ...


class Speech(Protocol):
    def say(self, text: str) -> None: ...


class StateListener(Protocol):
    def on_state(self, change: StateChange) -> None: ...


class LabelSimilarity(Protocol):
    """Semantic similarity of two labels in [-1, 1] (word embeddings; tests use a table)."""

    def similarity(self, a: str, b: str) -> float: ...


@dataclass
class Ports:
    """Everything the manager talks to. ``similarity`` None disables the alias question."""

    understanding: Understanding
    perception: Perception
    memory: Memory
    speech: Speech
    listener: StateListener | None = None
    similarity: LabelSimilarity | None = None
