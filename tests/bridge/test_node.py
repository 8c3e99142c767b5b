"""The node runtime in one process, two sessions: queryable replies, error replies, time-outs."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import Node, RemoteError, RequestTimeout, request, wait_alive

ROBOT = "nodetest"


class UpperNode(Node):
    component = "upper"

    def setup(self) -> None:
        self.serve("upper", self._upper)

    def _upper(self, payload: bytes) -> dict[str, Any]:
        obj = protocol.loads_object("upper", payload)
        if not isinstance(obj.get("text"), str):
            raise protocol.ProtocolError("malformed", "text must be a string")
        if obj["text"] == "boom":
            raise RuntimeError("handler bug")
        return {"text": obj["text"].upper()}


@pytest.fixture
def sessions(free_port: int) -> Iterator[tuple[zenoh.Session, zenoh.Session]]:
    endpoint = f"tcp/127.0.0.1:{free_port}"
    with (
        zenoh.open(ZenohSettings(listen=[endpoint], robot=ROBOT).to_zenoh()) as server,
        zenoh.open(ZenohSettings(listen=[], connect=[endpoint], robot=ROBOT).to_zenoh()) as client,
    ):
        yield server, client


def test_queryable_answers_and_reports_errors(sessions: tuple[zenoh.Session, zenoh.Session]) -> None:
    server, client = sessions
    with UpperNode(server, ROBOT):
        assert wait_alive(client, ROBOT, "upper", timeout=10)
        key = protocol.key(ROBOT, "upper")
        assert request(client, key, {"text": "mug"}, timeout=5) == {"text": "MUG"}
        with pytest.raises(RemoteError) as malformed:
            request(client, key, {"text": 3}, timeout=5)
        assert malformed.value.code == "malformed"
        with pytest.raises(RemoteError) as internal:
            request(client, key, {"text": "boom"}, timeout=5)
        assert internal.value.code == "internal"
        assert request(client, key, {"text": "still up"}, timeout=5) == {"text": "STILL UP"}


def test_request_to_missing_component_times_out(sessions: tuple[zenoh.Session, zenoh.Session]) -> None:
    _, client = sessions
    with pytest.raises(RequestTimeout):
        request(client, protocol.key(ROBOT, "nobody/home"), {}, timeout=0.5)


def test_oversized_payload_is_rejected() -> None:
    with pytest.raises(protocol.ProtocolError) as too_large:
        protocol.SpeechIn.parse(b" " * (protocol.MAX_SIZE[protocol.SPEECH_IN] + 1))
    assert too_large.value.code == "too_large"


class StalledNode(Node):
    """Subscribes drop-oldest with slack; its handler stalls on the first sample until released."""

    component = "stalled"

    def __init__(self, session: zenoh.Session, robot: str, keep: int) -> None:
        self.keep, self.handled = keep, []
        self.stalled, self.release = threading.Event(), threading.Event()
        super().__init__(session, robot)

    def setup(self) -> None:
        self.subscribe("frames", self._on_sample, latest_only=True, keep=self.keep)

    def _on_sample(self, payload: bytes) -> None:
        self.stalled.set()
        self.release.wait(30)
        self.handled.append(int(payload))


def test_a_stalled_drop_oldest_handler_still_gets_the_newest_it_keeps(
    sessions: tuple[zenoh.Session, zenoh.Session],
) -> None:
    """The viewer's camera subscription: a handler held up for a few frames (waiting for the scene's
    lock) drops none of the ``keep`` newest; with one kept, a replay's saved session lost a frame."""
    server, client = sessions
    with StalledNode(server, ROBOT, keep=4) as node:
        assert wait_alive(client, ROBOT, "stalled", timeout=10)
        key = protocol.key(ROBOT, "frames")
        client.put(key, b"0")
        assert node.stalled.wait(10)
        for i in range(1, 6):
            client.put(key, str(i).encode())
        time.sleep(1.0)  # let the five reach the subscriber's ring on loopback
        node.release.set()
        deadline = time.monotonic() + 10
        while 5 not in node.handled and time.monotonic() < deadline:
            time.sleep(0.05)
    assert node.handled[0] == 0 and {2, 3, 4, 5} <= set(node.handled)
