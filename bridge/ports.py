"""The dialogue manager's ports implemented over Zenoh (the contracts of docs/PROTOCOL.md).

The manager never knows it talks to other processes: each port turns a call into a request on a
queryable (with a time-out) or a publication, and every failure into ``PortError`` naming the
component, which the manager answers politely.
"""

from __future__ import annotations

import base64
import json
import logging
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import zenoh

from bridge import protocol
from bridge.node import RemoteError, RequestTimeout, request
from dialogue.ports import (
    CollectPurpose,
    CollectRequest,
    CollectResult,
    CollectStatus,
    Intent,
    KnownLabel,
    PortError,
    Recognition,
    Scene,
    SceneObject,
    StateChange,
    Understood,
    ViewsProgress,
)

log = logging.getLogger(__name__)
SETTLED_FRAMES = 5  # a track this young may still be the hand (vision's TrackerConfig.confirm_frames)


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

    def ask(self, relative: str, payload: dict[str, Any], timeout: float) -> dict[str, Any]:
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
        reply = self.ask(protocol.NLU_PARSE, {"text": text}, self.timeout)
        return Understood(Intent.parse(reply["intent"]), float(reply["confidence"]), reply.get("entity"))


class ZenohMemory(Client):
    def __init__(self, session: zenoh.Session, robot: str, timeouts: Timeouts) -> None:
        super().__init__(session, robot, "memory")
        self.timeout = timeouts.memory_s

    def learn(self, label: str, views: Sequence[object]) -> None:
        collected = [v for v in views if isinstance(v, CollectedViews) and len(v.features)]
        if not collected:
            raise PortError("vision", "no views to learn from")
        features = np.concatenate([v.features for v in collected])
        payload = {
            "label": label,
            "features": protocol.encode_array(features),
            "backbone": collected[0].backbone,
        }
        self.ask(protocol.MEMORY_LEARN, payload, self.timeout)

    def recognise(self, views: object) -> Recognition:
        if not isinstance(views, CollectedViews) or not len(views.features):
            raise PortError("vision", "no views to recognise")
        payload = {"features": protocol.encode_array(views.features), "backbone": views.backbone}
        reply = self.ask(protocol.MEMORY_RECOGNIZE, payload, self.timeout)
        return Recognition(reply["label"] if reply["known"] else None, float(reply["confidence"]))

    def forget(self, label: str) -> bool:
        return bool(self.ask(protocol.MEMORY_FORGET, {"label": label}, self.timeout)["forgotten"])

    def labels(self) -> list[KnownLabel]:
        reply = self.ask(protocol.MEMORY_LABELS, {}, self.timeout)
        return [
            KnownLabel(item["label"], tuple(item["aliases"]), int(item["views"])) for item in reply["labels"]
        ]

    def alias(self, alias: str, label: str) -> None:
        self.ask(protocol.MEMORY_ALIAS, {"alias": alias, "label": label}, self.timeout)


class ZenohPerception(Client):
    """Scene from the latest ``vision/objects``; view collection through ``vision/collect`` on a thread."""

    def __init__(self, session: zenoh.Session, robot: str, timeouts: Timeouts) -> None:
        super().__init__(session, robot, "vision")
        self.grace = timeouts.collect_grace_s
        self.previews = False  # ask vision for a strip of the crops with each collection
        self._scene = Scene()
        self._stamp = 0.0  # of the newest vision/objects message
        self._ages: dict[int, int] = {}  # frames each visible track has been seen
        self._lock = threading.Condition()
        self.on_progress: Callable[[ViewsProgress], None] = lambda _: None
        self.on_collected: Callable[[CollectResult], None] = lambda _: None
        self.on_scene: Callable[[Scene], None] = lambda _: None

    def update_scene(self, message: dict[str, Any]) -> None:
        """Called for every ``vision/objects`` message; see ``_on_table`` for what counts as an object."""
        objects = self._on_table(message.get("objects", []))
        # Vision's ``focus`` is the moved object *or else the largest*, so it is not used: among several
        # objects the focus is the only one vision flags ``moving`` (Scene.focus), otherwise none.
        scene = Scene(tuple(SceneObject(str(o["track_id"]), o.get("moving") is True) for o in objects))
        with self._lock:
            changed = scene != self._scene
            self._scene = scene
            self._stamp = float(message.get("stamp", 0.0))
            self._lock.notify_all()
        if changed:
            self.on_scene(scene)

    def _on_table(self, reported: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """The objects the user can mean. Vision also reports untracked candidates (a hand alone, a
        speck), lost tracks while it waits to drop them, and young tracks that may still be the hand
        (the tracker drops those within SETTLED_FRAMES): a young track counts only when nothing
        settled is in view (an object just brought in)."""
        visible = [o for o in reported if is_candidate(o)]
        self._ages = {o["track_id"]: self._ages.get(o["track_id"], 0) + 1 for o in visible}
        settled = [o for o in visible if self._ages[o["track_id"]] >= SETTLED_FRAMES]
        return settled or visible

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
            protocol.key(self.robot, protocol.VISION_CANCEL), protocol.dumps({"request_id": request_id})
        )

    def progress(self, message: dict[str, Any]) -> None:
        """Called for every ``vision/progress`` message; the dialogue hears of views, not of the
        collection's start ("collected": 0, which is there for replays)."""
        if int(message["collected"]) == 0:
            return
        self.on_progress(
            ViewsProgress(int(message["request_id"]), int(message["collected"]), int(message["needed"]))
        )

    def _collect(self, collect: CollectRequest) -> None:
        payload = {
            "request_id": collect.request_id,
            "count": collect.n_views,
            "timeout_s": collect.timeout_s,
            "track_id": collect.object_id,
            "preview": self.previews,
            # learning waits for the user to bring the object; a recognition says at once that none is there
            "wait_for_object": collect.purpose == CollectPurpose.LEARN,
        }
        try:
            reply = self.ask(protocol.VISION_COLLECT, payload, collect.timeout_s + self.grace)
        except PortError as exc:
            self.on_collected(CollectResult(collect.request_id, CollectStatus.FAILED, message=str(exc)))
            return
        views = None
        if reply.get("features") is not None:
            features = protocol.decode_array(reply["features"], "features", ndim=2)
            preview = base64.b64decode(reply["preview"]) if reply.get("preview") else None
            views = CollectedViews(features, str(reply["backbone"]), preview)
        status = CollectStatus(reply["status"])
        self.on_collected(
            CollectResult(
                collect.request_id, status, views, int(reply.get("views", 0)), reply.get("message", "")
            )
        )


def is_candidate(obj: dict[str, Any]) -> bool:
    """A tracked object in view: not an untracked blob (a hand alone, a speck), not a lost track."""
    return obj.get("track_id") is not None and int(obj.get("points") or 0) > 0 and obj.get("status") != "lost"


class ZenohSpeech:
    def __init__(self, publisher: zenoh.Publisher, stamp: Callable[[], float]) -> None:
        self.publisher = publisher
        self.stamp = stamp

    def say(self, text: str) -> None:
        self.publisher.put(protocol.dumps(protocol.SpeechOut(text, self.stamp()).to_json()))


class ZenohStateListener:
    def __init__(self, publisher: zenoh.Publisher) -> None:
        self.publisher = publisher

    def on_state(self, change: StateChange) -> None:
        message = {
            "state": change.state,
            "previous": change.previous,
            "trigger": change.trigger,
            "label": change.label,
            "collected": change.collected,
            "total": change.total,
            "stamp": change.stamp,
            "details": change.details,
        }
        self.publisher.put(json.dumps(message).encode())
