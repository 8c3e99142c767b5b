"""The view node: joins the bus like any other node, only listens, and draws it in Rerun.

It subscribes to the camera (drop-oldest, so it never holds the camera back), vision's reports
and progress, both sides of the dialogue and its states, and the memory's recognitions; it asks
``memory/labels`` (a query, so it changes nothing) when the dialogue changes state, for each
label's GWR nodes and showings. Every payload is parsed with the typed classes of bridge.protocol.
"""

from __future__ import annotations

import logging

import zenoh

from bridge import protocol
from bridge.node import Node, Payload, RemoteError, RequestTimeout, call
from bridge.protocol import (
    CollectProgress,
    DialogueState,
    LabelsReply,
    LabelsRequest,
    Recognized,
    SpeechIn,
    SpeechOut,
    VisionObjects,
)
from bridge.view.scene import SceneLogger

log = logging.getLogger(__name__)
LABELS_TIMEOUT_S = 2.0
FRAME_SLACK = 4  # camera frames waiting for the scene's handler before the oldest is dropped


class ViewNode(Node):
    component = "view"

    def __init__(self, session: zenoh.Session, robot: str, *, scene: SceneLogger) -> None:
        super().__init__(session, robot)
        self.scene = scene

    def setup(self) -> None:
        # A few frames of slack: the handler waits for the scene's lock while a report is drawn, and a
        # replay sends the next frame as soon as vision is done (one kept: a frame lost under load).
        self.subscribe(protocol.CAMERA_RGBD, self.scene.frame, latest_only=True, keep=FRAME_SLACK)
        self.subscribe(protocol.VISION_OBJECTS, lambda p: self.scene.objects(VisionObjects.parse(p)))
        self.subscribe(protocol.VISION_PROGRESS, lambda p: self.scene.progress(CollectProgress.parse(p)))
        self.subscribe(protocol.SPEECH_IN, lambda p: self.scene.heard(SpeechIn.parse(p)))
        self.subscribe(protocol.SPEECH_OUT, lambda p: self.scene.said(SpeechOut.parse(p)))
        self.subscribe(protocol.DIALOGUE_STATE, self._on_state)
        self.subscribe(protocol.MEMORY_RECOGNIZED, lambda p: self.scene.recognized(Recognized.parse(p)))
        self._spawn("view:labels", self.ask_labels)

    def _on_state(self, payload: Payload) -> None:
        self.scene.state(DialogueState.parse(payload))
        self.ask_labels()

    def ask_labels(self) -> None:
        """What the memory knows now; nothing when no memory node answers (it may run elsewhere, later)."""
        try:
            reply = call(self.session, self.robot, LabelsRequest(), LabelsReply, LABELS_TIMEOUT_S)
        except (RequestTimeout, RemoteError) as exc:
            log.debug("view: no labels from memory: %s", exc)
            return
        self.scene.labels(reply)
