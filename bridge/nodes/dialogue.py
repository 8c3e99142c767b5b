"""The dialogue node: the dialogue manager wired to the rest of the robot through Zenoh ports.

It listens to ``speech/in``, ``vision/objects``, ``vision/progress``, ``errors`` and the liveliness of
the other components, feeds them to the manager as events, and drives the manager's timers.
"""

from __future__ import annotations

import logging
import time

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
from dialogue.config import DialogueConfig
from dialogue.machine import DialogueManager
from dialogue.ports import LabelSimilarity, Ports

log = logging.getLogger(__name__)
WATCHED = ("camera", "vision", "memory", "nlu")
TICK_S = 0.1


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
    ) -> None:
        super().__init__(session, robot)
        self.config = config or DialogueConfig()
        self.similarity = similarity
        self.timeouts = timeouts or Timeouts()
        self.manager: DialogueManager | None = None

    def setup(self) -> None:
        self.perception = ZenohPerception(self.session, self.robot, self.timeouts)
        ports = Ports(
            understanding=ZenohUnderstanding(self.session, self.robot, self.timeouts),
            perception=self.perception,
            memory=ZenohMemory(self.session, self.robot, self.timeouts),
            speech=ZenohSpeech(self.publisher(protocol.SPEECH_OUT), time.time),
            listener=ZenohStateListener(self.publisher(protocol.DIALOGUE_STATE)),
            similarity=self.similarity,
        )
        manager = DialogueManager(ports, self.config)
        self.manager = manager
        self.perception.on_progress = manager.on_views_progress
        self.perception.on_collected = manager.on_views_collected
        self.perception.on_scene = manager.on_scene
        self.subscribe(protocol.SPEECH_IN, self._on_speech)
        self.subscribe(protocol.VISION_OBJECTS, self._on_objects, latest_only=True)
        self.subscribe(protocol.VISION_PROGRESS, self._on_progress)
        self.subscribe(protocol.ERRORS, self._on_error)
        self._declared.append(watch_alive(self.session, self.robot, self._on_alive))
        self._spawn("dialogue:timers", self._drive_timers)

    def _on_speech(self, payload: Payload) -> None:
        heard = protocol.SpeechIn.parse(payload)
        assert self.manager is not None
        self.manager.on_user_utterance(heard.text, heard.source, heard.confidence)

    def _on_objects(self, payload: Payload) -> None:
        self.perception.update_scene(protocol.VisionObjects.parse(payload))

    def _on_progress(self, payload: Payload) -> None:
        self.perception.progress(protocol.CollectProgress.parse(payload))

    def _on_alive(self, component: str, up: bool) -> None:
        if component not in WATCHED or self.manager is None:
            return
        if up:
            self.manager.on_component_up(component)
        else:
            self.manager.on_component_down(component)

    def _on_error(self, payload: Payload) -> None:
        event = protocol.ErrorEvent.parse(payload)
        if event.component == "nlu" and event.code == "restarted":
            log.warning("the NLU server was restarted: %s", event.message)
            if self.manager is not None:  # the user hears that understanding was down, and is back
                self.manager.on_component_down("nlu")
                self.manager.on_component_up("nlu")

    def _drive_timers(self) -> None:
        while not self.stopping.wait(TICK_S):
            if self.manager is not None and self.manager.next_deadline() is not None:
                self.manager.tick()
