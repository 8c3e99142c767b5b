"""The NLU node: intent and entity of an utterance behind the ``nlu/parse`` queryable.

When the Rasa server dies and is restarted, the node publishes an ``errors`` event with code
``restarted`` so the dialogue can tell the user why an answer was slow.
"""

from __future__ import annotations

import zenoh

from bridge import protocol
from bridge.node import Node, Payload
from nlu import NLUBackend, NLUConfig, NLUError, create_backend


class NLUNode(Node):
    component = "nlu"

    def __init__(
        self,
        session: zenoh.Session,
        robot: str,
        *,
        config: NLUConfig | None = None,
        backend: NLUBackend | None = None,
    ) -> None:
        """Serve ``backend`` (owned by the caller), or one made from ``config`` (owned by the node)."""
        super().__init__(session, robot)
        self._owns_backend = backend is None
        self.backend = backend or create_backend(config, on_restart=self._restarted)

    def setup(self) -> None:
        self.serve(protocol.NLU_PARSE, self._parse)

    def close(self) -> None:
        super().close()
        if self._owns_backend:
            self.backend.close()

    def _parse(self, payload: Payload) -> protocol.ParseReply:
        request = protocol.ParseRequest.parse(payload)  # at most MAX_TEXT characters
        try:
            result = self.backend.parse(request.text)
        except NLUError as exc:  # the Rasa server died twice: say so, do not guess
            raise protocol.ProtocolError("unavailable", str(exc)) from None
        return protocol.ParseReply(
            text=result.text,
            intent=result.intent,
            confidence=round(result.confidence, 4),
            entity=result.entity,
            ranking=tuple(protocol.Ranked(s.name, round(s.confidence, 4)) for s in result.ranking),
            backend=self.backend.name,
        )

    def _restarted(self, reason: str) -> None:
        self._report(protocol.NLU_PARSE, protocol.ProtocolError("restarted", reason))
