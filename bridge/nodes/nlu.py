"""The NLU node: intent and entity of an utterance behind the ``nlu/parse`` queryable.

When the Rasa server dies and is restarted, the node publishes an ``errors`` event with code
``restarted`` so the dialogue can tell the user why an answer was slow.
"""

from __future__ import annotations

from typing import Any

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

    def _parse(self, payload: Payload) -> dict[str, Any]:
        request = protocol.loads_object(protocol.NLU_PARSE, payload)
        text = request.get("text")
        if not isinstance(text, str):
            raise protocol.ProtocolError("malformed", f"{protocol.NLU_PARSE}: 'text' must be a string")
        try:
            result = self.backend.parse(text)
        except NLUError as exc:  # the Rasa server died twice: say so, do not guess
            raise protocol.ProtocolError("unavailable", str(exc)) from None
        return {**result.to_dict(), "backend": self.backend.name}

    def _restarted(self, reason: str) -> None:
        self._report(protocol.NLU_PARSE, protocol.ProtocolError("restarted", reason))
