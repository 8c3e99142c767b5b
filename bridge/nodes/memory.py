"""The learner node: the per-class GWR learner and its SQLite perceptual memory behind ``memory/*``.

Each request is validated here; the memory makes every change one transaction, so a node killed in
the middle of a learning episode leaves the knowledge of the episodes before it intact. Labels are
stored and looked up as ``nlu.canonical_label`` spells them (the one owner of label normalisation):
"The Mug", "mug " and "my mug" from a client are the one object "mug".
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import Any

import zenoh

from bridge import protocol
from bridge.node import Node, Payload
from bridge.protocol import ProtocolError
from gwr.config import LearnerConfig
from gwr.learner import LabelConflictError, UnknownLabelError
from gwr.memory import PerceptualMemory, PerceptualMemoryError
from nlu.labels import canonical_label

log = logging.getLogger(__name__)


class MemoryNode(Node):
    component = "memory"

    def __init__(
        self, session: zenoh.Session, robot: str, *, path: Path, config: LearnerConfig | None = None
    ) -> None:
        super().__init__(session, robot)
        self.path = path
        self.config = config
        # Opened without naming a backbone: the file says which one it holds; the first learning
        # request of a new memory decides it (see _learning_memory).
        self.memory = PerceptualMemory(path, config=config)
        self._backbone_named = False
        log.info(
            "perceptual memory %s: %d labels, backbone %s",
            path,
            len(self.memory.learner),
            self.memory.backbone,
        )

    def setup(self) -> None:
        self._recognized = self.publisher(protocol.MEMORY_RECOGNIZED)
        self.serve(protocol.MEMORY_LEARN, self._guarded(self._learn))
        self.serve(protocol.MEMORY_RECOGNIZE, self._guarded(self._recognize))
        self.serve(protocol.MEMORY_FORGET, self._guarded(self._forget))
        self.serve(protocol.MEMORY_LABELS, self._guarded(self._labels))
        self.serve(protocol.MEMORY_ALIAS, self._guarded(self._alias))

    def close(self) -> None:
        super().close()
        self.memory.close()

    def _guarded(self, handler: Any) -> Any:
        """Turn the learner's own errors into error replies with a code the caller can act on."""

        def run(payload: Payload) -> dict[str, Any]:
            try:
                return handler(payload)
            except ProtocolError:
                raise
            except UnknownLabelError as exc:
                raise ProtocolError("unknown_label", str(exc)) from None
            except LabelConflictError as exc:
                raise ProtocolError("label_conflict", str(exc)) from None
            except PerceptualMemoryError as exc:
                raise ProtocolError("memory", str(exc)) from None
            except ValueError as exc:
                raise ProtocolError("malformed", str(exc)) from None

        return run

    def _check_backbone(self, relative: str, backbone: str) -> None:
        if self.memory.backbone not in (None, backbone):
            raise ProtocolError(
                "backbone_mismatch",
                f"{relative}: features from {backbone!r}, memory holds {self.memory.backbone!r}: "
                "run with the features it was learned with, or teach the objects again into a new memory",
            )

    def _learning_memory(self, backbone: str, dim: int) -> PerceptualMemory:
        """The memory, reopened naming its backbone the first time it learns."""
        if not self._backbone_named:
            self.memory.close()
            self.memory = PerceptualMemory(self.path, backbone=backbone, dim=dim, config=self.config)
            self._backbone_named = True
        return self.memory

    def _learn(self, payload: Payload) -> protocol.LearnReply:
        """Features were checked by the protocol: finite, each view's norm bounded (no overflow in
        the learner's L2 normalisation, so no all-zero weights)."""
        request = protocol.LearnRequest.parse(payload)
        self._check_backbone(protocol.MEMORY_LEARN, request.backbone)
        label = _label(request.label, protocol.MEMORY_LEARN)
        memory = self._learning_memory(request.backbone, int(request.features.shape[1]))
        result = memory.learn(label, request.features)
        return protocol.LearnReply(result.label, result.created, result.views, result.nodes)

    def _recognize(self, payload: Payload) -> protocol.RecognizeReply:
        request = protocol.RecognizeRequest.parse(payload)
        self._check_backbone(protocol.MEMORY_RECOGNIZE, request.backbone)
        if not len(self.memory.learner):
            empty = protocol.RecognizeReply(None, None, False, 0.0, None)
            self._publish_recognized(empty)
            return empty
        answer = self.memory.recognize(request.features)
        reply = protocol.RecognizeReply(
            label=answer.label if answer.known else None,
            best=answer.label,
            known=answer.known,
            confidence=answer.confidence,
            distance=answer.distance,
            ranking=tuple(protocol.Candidate(r.label, r.distance, r.score) for r in answer.ranking),
        )
        self._publish_recognized(reply)
        return reply

    def _publish_recognized(self, reply: protocol.RecognizeReply) -> None:
        """The answer for viewers (``memory/recognized``), with the threshold it was held against."""
        threshold = self.memory.config.unknown_threshold
        finite = threshold if math.isfinite(threshold) else None
        try:
            self._recognized.put(protocol.Recognized(reply, finite, time.time()).encode())
        except zenoh.ZError as exc:  # closing: the one who asked still gets the reply
            log.warning("memory/recognized not published: %s", exc)

    def _forget(self, payload: Payload) -> protocol.ForgetReply:
        text = protocol.ForgetRequest.parse(payload).label
        label = canonical_label(text)
        if label is None:  # no label can be stored under it: nothing to forget
            return protocol.ForgetReply(text, False)
        try:
            return protocol.ForgetReply(self.memory.forget(label), True)
        except UnknownLabelError:
            return protocol.ForgetReply(label, False)

    def _labels(self, payload: Payload) -> protocol.LabelsReply:
        protocol.LabelsRequest.parse(payload or b"{}")
        return protocol.LabelsReply(
            tuple(
                protocol.LabelInfo(s.label, tuple(s.aliases), s.nodes, s.views, s.episodes)
                for s in self.memory.labels()
            )
        )

    def _alias(self, payload: Payload) -> protocol.AliasReply:
        request = protocol.AliasRequest.parse(payload)
        alias = _label(request.alias, protocol.MEMORY_ALIAS, "alias")
        label = self.memory.alias(alias, _label(request.label, protocol.MEMORY_ALIAS))
        aliases = next((s.aliases for s in self.memory.labels() if s.label == label), ())
        return protocol.AliasReply(label, tuple(aliases))


def _label(text: str, relative: str, field: str = "label") -> str:
    """A request's label in its canonical spelling; text that is no label (no letter, a sentence) is
    a malformed request."""
    label = canonical_label(text)
    if label is None:
        raise ProtocolError("malformed", f"{relative}: field {field!r} is no object label: {text[:80]!r}")
    return label
