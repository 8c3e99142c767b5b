"""The dialogue node: the dialogue manager wired to the rest of the robot through Zenoh ports.

This is the one wiring of the manager to the bus: a deployment (``serve``), ``chat``, the demo,
``test-dialogues`` and ``replay`` all run this node. It listens to ``speech/in``, ``vision/objects``,
``vision/progress``, ``errors`` and the liveliness of the other components; each becomes one event
on the node's ``dialogue.loop.EventLoop``, so the manager only ever runs on that loop's thread (a
collection's reply too), and its timers fire there. In-process drivers talk to the node through
``hear`` (an utterance, optionally with the NLU result given, as a scripted dialogue forces it) and
wait for the robot to finish reacting with ``wait_idle``; ``said`` counts what the robot said.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

import zenoh

from bridge import protocol
from bridge.node import Node, Payload, watch_alive
from bridge.ports import (
    Timeouts,
    ZenohMemory,
    ZenohPerception,
    ZenohSpeech,
    ZenohStateListener,
    ZenohUnderstanding,
)
from dialogue.clock import Clock
from dialogue.config import DialogueConfig
from dialogue.loop import EventLoop
from dialogue.machine import DialogueManager
from dialogue.ports import LabelSimilarity, Ports, Understood

log = logging.getLogger(__name__)
WATCHED = ("camera", "vision", "memory", "nlu")
PortsHook = Callable[[Ports], Ports]


class _CountingSpeech:
    """The manager's Speech port: publishes on ``speech/out`` and counts the lines (for drivers)."""

    def __init__(self, inner: ZenohSpeech, changed: threading.Condition) -> None:
        self.inner = inner
        self.changed = changed
        self.count = 0

    def say(self, text: str) -> None:
        self.inner.say(text)
        with self.changed:
            self.count += 1
            self.changed.notify_all()


class DialogueNode(Node):
    component = "dialogue"

    def __init__(
        self,
        session: zenoh.Session,
        robot: str,
        *,
        config: DialogueConfig | None = None,
        similarity: LabelSimilarity | None = None,
        timeouts: Timeouts | None = None,
        clock: Clock = time.monotonic,
        previews: bool = False,
        ports_hook: PortsHook | None = None,
    ) -> None:
        """``clock``: the manager's (a scripted ``wait:`` moves an OffsetClock); ``previews``: ask
        vision for a strip of the crops with each collection; ``ports_hook``: the ports the manager
        gets, from the node's own (a driver that watches what is learned or said wraps them)."""
        super().__init__(session, robot)
        self.config = config or DialogueConfig()
        self.similarity = similarity
        self.timeouts = timeouts or Timeouts()
        self.clock = clock
        self.previews = previews
        self.ports_hook = ports_hook
        self.manager: DialogueManager | None = None
        self.loop: EventLoop | None = None
        self._counted = threading.Condition()
        self._heard = 0  # utterances handed to the manager

    def setup(self) -> None:
        self.perception = ZenohPerception(self.session, self.robot, self.timeouts)
        self.perception.previews = self.previews
        self._speech = _CountingSpeech(
            ZenohSpeech(self.publisher(protocol.SPEECH_OUT), time.time), self._counted
        )
        ports = Ports(
            understanding=ZenohUnderstanding(self.session, self.robot, self.timeouts),
            perception=self.perception,
            memory=ZenohMemory(self.session, self.robot, self.timeouts),
            speech=self._speech,
            listener=ZenohStateListener(self.publisher(protocol.DIALOGUE_STATE)),
            similarity=self.similarity,
        )
        if self.ports_hook is not None:
            ports = self.ports_hook(ports)
        manager = DialogueManager(ports, self.config, clock=self.clock)
        self.manager = manager
        self.loop = loop = EventLoop(manager)
        self.perception.on_progress = manager.on_views_progress  # called on the loop (see _on_progress)
        self.perception.on_scene = manager.on_scene  # likewise (see _on_objects)
        self.perception.on_collected = lambda result: loop.post(manager.on_views_collected, result)
        self.subscribe(protocol.SPEECH_IN, self._on_speech)
        self.subscribe(protocol.VISION_OBJECTS, self._on_objects, latest_only=True)
        self.subscribe(protocol.VISION_PROGRESS, self._on_progress)
        self.subscribe(protocol.ERRORS, self._on_error)
        self._declared.append(watch_alive(self.session, self.robot, self._on_alive))

    def close(self) -> None:
        if self.loop is not None:  # first: no event may publish while the publishers are undeclared
            self.loop.close()
        super().close()

    # --- for drivers in this process ---------------------------------------------------------------

    def hear(
        self,
        text: str,
        source: str = "typed",
        confidence: float | None = None,
        understood: Understood | None = None,
    ) -> None:
        """An utterance, as if it came on ``speech/in``; ``understood`` skips the NLU."""
        assert self.loop is not None and self.manager is not None, "start the node first"
        self.loop.post(self._hand_over, text, source, confidence, understood)

    def advance(self, seconds: float) -> None:
        """Move the manager's clock (an OffsetClock) ahead and fire what became due."""
        advance = getattr(self.clock, "advance", None)
        if advance is None:
            raise TypeError("this node's clock cannot be moved")
        assert self.loop is not None and self.manager is not None
        self.loop.post(advance, seconds)
        self.loop.post(self.manager.tick)

    @property
    def said(self) -> int:
        """How many lines the robot has said since the node started."""
        with self._counted:
            return self._speech.count

    @property
    def heard(self) -> int:
        """How many utterances (``speech/in`` or ``hear``) the manager has handled."""
        with self._counted:
            return self._heard

    def wait_idle(
        self,
        timeout: float,
        *,
        heard: int | None = None,
        expected: Callable[[], bool] | None = None,
    ) -> bool:
        """Until the robot has finished reacting (``dialogue.loop.EventLoop.wait_idle``); ``heard``:
        first until that many utterances were handled (one published on ``speech/in`` is on its way)."""
        assert self.loop is not None
        ready = None if heard is None else (lambda: self.heard >= heard)
        return self.loop.wait_idle(timeout, ready=ready, expected=expected)

    def scene_after(self, stamp: float, timeout: float) -> bool:
        """Until the manager's scene comes from a frame stamped ``stamp`` or later (a change of what
        the camera sees has reached the dialogue)."""
        return self.perception.wait_for_frame(stamp - 1e-9, timeout)

    # --- the bus -------------------------------------------------------------------------------------

    def _hand_over(
        self, text: str, source: str, confidence: float | None, understood: Understood | None
    ) -> None:
        assert self.manager is not None
        try:
            self.manager.on_user_utterance(text, source, confidence, understood)
        finally:
            with self._counted:
                self._heard += 1
                self._counted.notify_all()

    def _post(self, work: Callable[..., object], *args: object) -> None:
        assert self.loop is not None
        self.loop.post(work, *args)

    def _on_speech(self, payload: Payload) -> None:
        heard = protocol.SpeechIn.parse(payload)
        self._post(self._hand_over, heard.text, heard.source, heard.confidence, None)

    def _on_objects(self, payload: Payload) -> None:
        self._post(self.perception.update_scene, protocol.VisionObjects.parse(payload))

    def _on_progress(self, payload: Payload) -> None:
        self._post(self.perception.progress, protocol.CollectProgress.parse(payload))

    def _on_alive(self, component: str, up: bool) -> None:
        if component not in WATCHED or self.manager is None:
            return
        self._post(self.manager.on_component_up if up else self.manager.on_component_down, component)

    def _on_error(self, payload: Payload) -> None:
        event = protocol.ErrorEvent.parse(payload)
        if event.component == "nlu" and event.code == "restarted":
            log.warning("the NLU server was restarted: %s", event.message)
            if self.manager is not None:  # the user hears that understanding was down, and is back
                self._post(self.manager.on_component_down, "nlu")
                self._post(self.manager.on_component_up, "nlu")
