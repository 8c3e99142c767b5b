"""The dialogue manager's ports implemented over Zenoh (the contracts of docs/PROTOCOL.md).

The manager never knows it talks to other processes: each port turns a call into a request on a
queryable (with a time-out) or a publication, and every failure into ``PortError`` naming the
component, which the manager answers politely.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import zenoh

from bridge import protocol
from bridge.node import R, RemoteError, RequestTimeout, call, request
from dialogue.ports import (
    CollectPurpose,
    CollectRequest,
    CollectResult,
    CollectStatus,
    Intent,
    KnownLabel,
    MemoryAnswer,
    PortError,
    Scene,
    SceneObject,
    StateChange,
    Understood,
    ViewsProgress,
)

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Timeouts:
    """How long each kind of request may take before the component counts as not answering."""

    nlu_s: float = 10.0
    memory_s: float = 30.0
    collect_grace_s: float = 10.0  # on top of the collection's own time-out


@dataclass(frozen=True)
class CollectedViews:
    """The opaque views handle the manager passes from perception to memory: features + their backbone."""

    features: npt.NDArray[np.float32]
    backbone: str
    preview_png: bytes | None = None  # a strip of the colour crops, when asked for


class Client:
    def __init__(self, session: zenoh.Session, robot: str, component: str) -> None:
        self.session = session
        self.robot = robot
        self.component = component

    def call(self, message: protocol.Message, answer: type[R], timeout: float) -> R:
        """Send a request message, parse the reply; any failure is a PortError naming the component."""
        try:
            return call(self.session, self.robot, message, answer, timeout)
        except RequestTimeout:
            raise PortError(self.component, "did not answer in time") from None
        except RemoteError as exc:
            raise PortError(self.component, str(exc)) from None

    def ask(self, relative: str, payload: dict[str, Any], timeout: float) -> dict[str, Any]:
        """An untyped request (for tools); the ports use ``call``."""
        try:
            return request(self.session, protocol.key(self.robot, relative), payload, timeout)
        except RequestTimeout:
            raise PortError(self.component, "did not answer in time") from None
        except RemoteError as exc:
            raise PortError(self.component, str(exc)) from None


class ZenohUnderstanding(Client):
    def __init__(self, session: zenoh.Session, robot: str, timeouts: Timeouts) -> None:
        super().__init__(session, robot, "nlu")
        self.timeout = timeouts.nlu_s

    def parse(self, text: str) -> Understood:
        reply = self.call(protocol.ParseRequest(text), protocol.ParseReply, self.timeout)
        return Understood(Intent.parse(reply.intent), reply.confidence, reply.entity)


class ZenohMemory(Client):
    def __init__(self, session: zenoh.Session, robot: str, timeouts: Timeouts) -> None:
        super().__init__(session, robot, "memory")
        self.timeout = timeouts.memory_s

    def learn(self, label: str, views: Sequence[object]) -> None:
        collected = [v for v in views if isinstance(v, CollectedViews) and len(v.features)]
        if not collected:
            raise PortError("vision", "no views to learn from")
        features = np.concatenate([v.features for v in collected])
        request = protocol.LearnRequest(label, features, collected[0].backbone)
        self.call(request, protocol.LearnReply, self.timeout)

    def recognize(self, views: object) -> MemoryAnswer:
        if not isinstance(views, CollectedViews) or not len(views.features):
            raise PortError("vision", "no views to recognise")
        request = protocol.RecognizeRequest(views.features, views.backbone)
        reply = self.call(request, protocol.RecognizeReply, self.timeout)
        return MemoryAnswer(reply.label if reply.known else None, reply.confidence)

    def forget(self, label: str) -> bool:
        return self.call(protocol.ForgetRequest(label), protocol.ForgetReply, self.timeout).forgotten

    def labels(self) -> list[KnownLabel]:
        reply = self.call(protocol.LabelsRequest(), protocol.LabelsReply, self.timeout)
        return [KnownLabel(item.label, item.aliases, item.views) for item in reply.labels]

    def alias(self, alias: str, label: str) -> None:
        self.call(protocol.AliasRequest(alias, label), protocol.AliasReply, self.timeout)


class ZenohPerception(Client):
    """Scene from the latest ``vision/objects``; view collection through ``vision/collect`` on a thread."""

    def __init__(self, session: zenoh.Session, robot: str, timeouts: Timeouts) -> None:
        super().__init__(session, robot, "vision")
        self.grace = timeouts.collect_grace_s
        self.previews = False  # ask vision for a strip of the crops with each collection
        self._scene = Scene()
        self._stamp = 0.0  # of the newest vision/objects message
        self._lock = threading.Condition()
        self.on_progress: Callable[[ViewsProgress], None] = lambda _: None
        self.on_collected: Callable[[CollectResult], None] = lambda _: None
        self.on_scene: Callable[[Scene], None] = lambda _: None

    def update_scene(self, message: protocol.VisionObjects) -> None:
        """Called for every ``vision/objects`` message: the scene is vision's decision, read, not
        re-decided. Its focus is the one object marked moving (so ``Scene.focus`` is vision's focus),
        none when vision finds the scene ambiguous; a message without a decision shows nothing."""
        decision = message.scene or protocol.SceneDecision()
        scene = Scene(tuple(SceneObject(str(i), i == decision.focus) for i in decision.candidates))
        with self._lock:
            changed = scene != self._scene
            self._scene = scene
            self._stamp = message.stamp
            self._lock.notify_all()
        if changed:
            self.on_scene(scene)

    def scene(self) -> Scene:
        with self._lock:
            return self._scene

    @property
    def last_stamp(self) -> float:
        with self._lock:
            return self._stamp

    def wait_for_frame(self, after: float, timeout: float) -> bool:
        """Block until vision has processed a frame stamped after ``after`` (a scene change took effect)."""
        with self._lock:
            return self._lock.wait_for(lambda: self._stamp > after, timeout)

    def start_collect(self, collect: CollectRequest) -> None:
        threading.Thread(target=self._collect, args=(collect,), name="collect", daemon=True).start()

    def cancel_collect(self, request_id: int) -> None:
        self.session.put(
            protocol.key(self.robot, protocol.VISION_CANCEL), protocol.CollectCancel(request_id).encode()
        )

    def progress(self, message: protocol.CollectProgress) -> None:
        """Called for every ``vision/progress`` message; the dialogue hears of views, not of the
        collection's start ("collected": 0, which is there for replays)."""
        if message.collected == 0:
            return
        self.on_progress(ViewsProgress(message.request_id, message.collected, message.needed))

    def _collect(self, collect: CollectRequest) -> None:
        request = collect_request(collect, preview=self.previews)
        try:
            reply = self.call(request, protocol.CollectReply, collect.timeout_s + self.grace)
            views = collected_views(reply)
        except (PortError, protocol.ProtocolError) as exc:
            self.on_collected(CollectResult(collect.request_id, CollectStatus.FAILED, message=str(exc)))
            return
        status = CollectStatus(reply.status)
        self.on_collected(CollectResult(collect.request_id, status, views, reply.views, reply.message))


def collect_request(collect: CollectRequest, *, preview: bool = False) -> protocol.CollectRequest:
    """The one place a manager's collection becomes a ``vision/collect`` request: learning waits for
    the user to bring the object, a recognition says at once that none is there."""
    return protocol.CollectRequest(
        request_id=collect.request_id,
        count=collect.n_views,
        timeout_s=collect.timeout_s,
        track_id=collect.object_id,
        preview=preview,
        wait_for_object=collect.purpose == CollectPurpose.LEARN,
    )


def collected_views(reply: protocol.CollectReply) -> CollectedViews | None:
    """The views handle of a collection's reply (None: no views were gathered)."""
    if reply.features is None:
        return None
    return CollectedViews(reply.features, reply.backbone, reply.preview_png())


class ZenohSpeech:
    def __init__(self, publisher: zenoh.Publisher, stamp: Callable[[], float]) -> None:
        self.publisher = publisher
        self.stamp = stamp

    def say(self, text: str) -> None:
        self.publisher.put(protocol.SpeechOut(text, self.stamp()).encode())


class ZenohStateListener:
    def __init__(self, publisher: zenoh.Publisher) -> None:
        self.publisher = publisher

    def on_state(self, change: StateChange) -> None:
        self.publisher.put(protocol.DialogueState.from_change(change).encode())
