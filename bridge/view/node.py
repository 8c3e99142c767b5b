"""The view node: joins the bus like any other node, only listens, and draws it in Rerun.

It subscribes to the camera (drop-oldest, so it never holds the camera back), vision's reports
and progress, both sides of the dialogue and its states, and the memory's recognitions; it asks
``memory/labels`` (a query, so it changes nothing) when the dialogue changes state, for each
label's GWR nodes and showings. Every payload is parsed with the typed classes of bridge.protocol.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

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
DRAIN_S = 10.0  # at close, for the reports and the dialogue already received to be drawn
FRAME_WAIT_S = 2.0  # then for the frames that reports received before them still wait for


class ViewNode(Node):
    component = "view"

    def __init__(self, session: zenoh.Session, robot: str, *, scene: SceneLogger) -> None:
        super().__init__(session, robot)
        self.scene = scene

    def setup(self) -> None:
        # A few frames of slack: the handler waits for the scene's lock while a report is drawn, and a
        # replay sends the next frame as soon as vision is done (one kept: a frame lost under load).
        self.subscribe(protocol.CAMERA_RGBD, self.scene.frame, latest_only=True, keep=FRAME_SLACK)
        for relative, handler in self._reports().items():
            self.subscribe(relative, handler)
        self._spawn("view:labels", self.ask_labels)

    def close(self) -> None:
        """What was sent before the close is drawn (``replay --save`` closes right after its last
        frame): the reports and the dialogue are drained first, while the camera's subscription still
        brings the frames that vision's reports wait for; a report whose frame never comes is drawn
        without it. (Closed at once, a drop-oldest ring loses the frames it holds.)"""
        self.drain(self._reports(), DRAIN_S)
        self.scene.finish(FRAME_WAIT_S)
        super().close()

    def _reports(self) -> dict[str, Callable[[Payload], None]]:
        """Every key but the camera's, with its handler: none is dropped, none waits for another."""
        return {
            protocol.VISION_OBJECTS: lambda p: self.scene.objects(VisionObjects.parse(p)),
            protocol.VISION_PROGRESS: lambda p: self.scene.progress(CollectProgress.parse(p)),
            protocol.SPEECH_IN: lambda p: self.scene.heard(SpeechIn.parse(p)),
            protocol.SPEECH_OUT: lambda p: self.scene.said(SpeechOut.parse(p)),
            protocol.DIALOGUE_STATE: self._on_state,
            protocol.MEMORY_RECOGNIZED: lambda p: self.scene.recognized(Recognized.parse(p)),
        }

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
