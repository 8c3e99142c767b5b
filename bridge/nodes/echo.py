"""A diagnostic node that answers every utterance on ``speech/in`` by echoing it on ``speech/out``.

Useful to check that two machines see each other (``apprentice serve --nodes echo``) before
starting the real service; the foundation's cross-process test runs it.
"""

from __future__ import annotations

import time

from bridge import protocol
from bridge.node import Node, Payload


class EchoNode(Node):
    component = "echo"

    def setup(self) -> None:
        self._out = self.publisher(protocol.SPEECH_OUT)
        self.subscribe(protocol.SPEECH_IN, self._on_speech)

    def _on_speech(self, payload: Payload) -> None:
        heard = protocol.SpeechIn.parse(payload)
        reply = protocol.SpeechOut(text=f"You said: {heard.text}", stamp=time.time())
        self._out.put(reply.encode())
