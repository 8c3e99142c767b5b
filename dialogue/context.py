"""What the dialogue manager's parts share: its ports, configuration, the episode, and the few things every
part does (say a sentence, look at the table, ask the memory what it knows, start or stop a collection).

Why a base class: the table names its callbacks as methods of one model; the interpreters, the conditions and
the actions live in their own modules (one concept each) and meet here.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from transitions import EventData

from dialogue.clock import Clock, Timers
from dialogue.config import DialogueConfig
from dialogue.episode import Episode
from dialogue.labels import usable
from dialogue.ports import (
    CollectPurpose,
    CollectRequest,
    KnownLabel,
    PortError,
    Ports,
    Scene,
    StateChange,
)
from dialogue.table import Field
from dialogue.templates import Templates

log = logging.getLogger("dialogue.machine")

WATCHDOG_GRACE_S = 2.0  # perception reports its own time-out first; this only catches a silent one


class Context:
    """The manager's shared state (set up by ``DialogueManager.__init__``) and shared helpers."""

    state: str  # set and changed by the machine only
    trigger: Callable[..., bool]  # transitions' model method: fire (or, while handling, queue) a trigger
    ports: Ports
    config: DialogueConfig
    templates: Templates
    clock: Clock
    timers: Timers
    episode: Episode
    down: set[str]
    spoken: list[str]
    _scene: Scene | None  # what the camera shows, looked at once per event
    _request: CollectRequest | None
    _request_seq: int
    _request_progressed: bool  # the collection in flight has reported a view
    _misunderstandings: int
    _answer_timeout_s: float

    def speak(self, key: str, slots: dict[str, Any]) -> None:
        """Say a row's template: the episode's label, known match and view count, unless the row says."""
        values: dict[str, Any] = {
            "label": self.episode.label,
            "known": self.episode.known_match,
            "count": self.episode.kept_count,
        }
        for name, value in slots.items():
            values[name] = getattr(self.episode, value.name) if isinstance(value, Field) else value
        self._say(key, **values)

    def _named(self, event: EventData) -> str | None:
        """The name an event is about: the one it carries, else the one the episode holds."""
        return event.kwargs.get("label") or self.episode.label

    def _look(self) -> Scene:
        if self._scene is None:
            self._scene = self.ports.perception.scene()
        return self._scene

    def _known(self) -> list[KnownLabel]:
        return usable(self.ports.memory.labels())

    def _collect(
        self, purpose: CollectPurpose, n_views: int, timeout_s: float, object_id: str | None = None
    ) -> None:
        self._cancel_collect()
        self.episode.purpose = purpose
        self._request_seq += 1
        self._request = CollectRequest(self._request_seq, purpose, n_views, timeout_s, object_id)
        self._request_progressed = False
        self.timers.arm("views", timeout_s + WATCHDOG_GRACE_S)
        self.ports.perception.start_collect(self._request)

    def _cancel_collect(self) -> None:
        self.timers.disarm("views")
        if self._request is not None:
            request, self._request = self._request, None
            try:
                self.ports.perception.cancel_collect(request.request_id)
            except PortError as exc:
                log.warning("could not cancel collection %d: %s", request.request_id, exc)

    def _say(self, key: str, **slots: Any) -> None:
        text = self.templates.render(key, **slots)
        if text:
            self.spoken.append(text)
            try:
                self.ports.speech.say(text)
            except Exception as exc:  # a mute robot still keeps its state and its transcript
                log.warning("could not say %r: %s", text, exc)

    def _change(self, previous: str, trigger: str, collected: int = 0, total: int = 0) -> StateChange:
        details = {}
        recognition = self.episode.recognition
        if recognition is not None:
            details = {
                "recognised": recognition.label or "unknown",
                "confidence": f"{recognition.confidence:.3f}",
            }
        return StateChange(
            state=self.state,
            previous=previous,
            trigger=trigger,
            label=self.episode.label,
            collected=collected,
            total=total,
            stamp=self.clock(),
            details=details,
        )

    def _publish(self, change: StateChange) -> None:
        if self.ports.listener is not None:
            try:
                self.ports.listener.on_state(change)
            except Exception as exc:  # publishing is best effort; the conversation goes on
                log.warning("could not publish the state: %s", exc)
