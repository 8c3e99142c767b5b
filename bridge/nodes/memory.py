"""The learner node: the per-class GWR learner and its SQLite perceptual memory behind ``memory/*``.

Each request is validated here; the memory makes every change one transaction, so a node killed in
the middle of a learning episode leaves the knowledge of the episodes before it intact.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import zenoh

from bridge import protocol
from bridge.node import Node, Payload
from bridge.protocol import ProtocolError
from gwr.config import LearnerConfig
from gwr.learner import LabelConflictError, UnknownLabelError
from gwr.memory import PerceptualMemory, PerceptualMemoryError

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

    def _features(self, relative: str, request: dict[str, Any]) -> Any:
        backbone = request.get("backbone")
        if not isinstance(backbone, str) or not backbone:
            raise ProtocolError("malformed", f"{relative}: 'backbone' must name the features' backbone")
        if self.memory.backbone not in (None, backbone):
            raise ProtocolError(
                "backbone_mismatch",
                f"{relative}: features from {backbone!r}, memory holds {self.memory.backbone!r}",
            )
        return protocol.decode_array(request.get("features"), "features", ndim=2)

    def _learning_memory(self, backbone: str, dim: int) -> PerceptualMemory:
        """The memory, reopened naming its backbone the first time it learns."""
        if not self._backbone_named:
            self.memory.close()
            self.memory = PerceptualMemory(self.path, backbone=backbone, dim=dim, config=self.config)
            self._backbone_named = True
        return self.memory

    def _learn(self, payload: Payload) -> dict[str, Any]:
        request = protocol.loads_object(protocol.MEMORY_LEARN, payload)
        label = _label(request, "label", protocol.MEMORY_LEARN)
        features = self._features(protocol.MEMORY_LEARN, request)
        memory = self._learning_memory(request["backbone"], int(features.shape[1]))
        result = memory.learn(label, features)
        return {
            "label": result.label,
            "created": result.created,
            "views": result.views,
            "nodes": result.nodes,
        }

    def _recognize(self, payload: Payload) -> dict[str, Any]:
        request = protocol.loads_object(protocol.MEMORY_RECOGNIZE, payload)
        features = self._features(protocol.MEMORY_RECOGNIZE, request)
        if not len(self.memory.learner):
            return {
                "label": None,
                "best": None,
                "known": False,
                "confidence": 0.0,
                "distance": None,
                "ranking": [],
            }
        answer = self.memory.recognize(features)
        return {
            "label": answer.label if answer.known else None,
            "best": answer.label,
            "known": answer.known,
            "confidence": answer.confidence,
            "distance": answer.distance,
            "ranking": [{"label": r.label, "distance": r.distance, "score": r.score} for r in answer.ranking],
        }

    def _forget(self, payload: Payload) -> dict[str, Any]:
        request = protocol.loads_object(protocol.MEMORY_FORGET, payload)
        label = _label(request, "label", protocol.MEMORY_FORGET)
        try:
            return {"label": self.memory.forget(label), "forgotten": True}
        except UnknownLabelError:
            return {"label": label, "forgotten": False}

    def _labels(self, payload: Payload) -> dict[str, Any]:
        protocol.loads_object(protocol.MEMORY_LABELS, payload or b"{}")
        return {
            "labels": [
                {"label": s.label, "aliases": list(s.aliases), "nodes": s.nodes, "views": s.views}
                for s in self.memory.labels()
            ]
        }

    def _alias(self, payload: Payload) -> dict[str, Any]:
        request = protocol.loads_object(protocol.MEMORY_ALIAS, payload)
        alias = _label(request, "alias", protocol.MEMORY_ALIAS)
        label = self.memory.alias(alias, _label(request, "label", protocol.MEMORY_ALIAS))
        aliases = next((s.aliases for s in self.memory.labels() if s.label == label), ())
        return {"label": label, "aliases": list(aliases)}


def _label(request: dict[str, Any], name: str, relative: str) -> str:
    value = request.get(name)
    if not isinstance(value, str) or not value.strip() or len(value) > 200:
        raise ProtocolError(
            "malformed", f"{relative}: {name!r} must be a non-empty string of at most 200 characters"
        )
    return value.strip()
