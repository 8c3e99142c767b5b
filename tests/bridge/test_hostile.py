"""A hostile client on a real robot service (issue 17, F5-F10): every bad message is refused with a
typed error, no request can hold vision, a spoofed liveliness token is no outage."""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import zenoh

from bridge import protocol
from bridge.node import Node, RemoteError, call, request, wait_alive, watch_alive
from bridge.service import ServiceConfig, factories
from bridge.world import open_loopback_pair
from nlu import NLUConfig

ROBOT = "local"
DEEP = b'{"text":' + b"[" * 1500 + b"]" * 1500 + b"}"


@dataclass
class Robot:
    client: zenoh.Session
    nodes: list[Node]
    errors: queue.Queue[protocol.ErrorEvent]
    said: queue.Queue[str]

    def key(self, relative: str) -> str:
        return protocol.key(ROBOT, relative)

    def say(self, text: str) -> None:
        self.client.put(self.key(protocol.SPEECH_IN), protocol.SpeechIn(text).encode())

    def answer(self, timeout: float = 60.0) -> list[str]:
        """The lines the robot says until the next answer to a question (or the time-out)."""
        lines = [self.said.get(timeout=timeout)]
        while "not working" in lines[-1] or "working again" in lines[-1]:
            lines.append(self.said.get(timeout=timeout))
        return lines

    def refusal(self, relative: str, payload: bytes, tries: int = 30) -> protocol.ErrorEvent:
        """The dialogue's error event for ``payload`` on ``relative``, sent again each second: the
        dialogue keeps only the newest vision/objects, so a real frame may overtake a bad one.

        The event is told by its message, the one the key's message class gives for this payload:
        a resent copy of an earlier case, reported late on a busy machine, is not taken for it."""
        message = _refusal_message(relative, payload)
        others: list[protocol.ErrorEvent] = []
        for _ in range(tries):
            self.client.put(self.key(relative), payload)
            try:
                while True:
                    event = self.errors.get(timeout=1.0)
                    if event.key == relative and event.component == "dialogue" and event.message == message:
                        return event
                    others.append(event)
            except queue.Empty:
                continue
        raise AssertionError(f"no error event {message!r} for the bad {relative} message; others: {others}")


def _refusal_message(relative: str, payload: bytes) -> str:
    try:
        protocol.MESSAGES[relative][0].parse(payload)
    except protocol.ProtocolError as error:
        return str(error)
    raise AssertionError(f"the bad {relative} message parses")


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Robot]:
    config = ServiceConfig(
        scene="synthetic:empty",
        nlu=NLUConfig(backend="builtin"),
        memory=Path(tmp_path_factory.mktemp("hostile")) / "memory.sqlite",
        features="handmade",
        similarity=False,
    )
    with open_loopback_pair() as (server, client):
        nodes = [
            f(server, ROBOT) for f in factories(["camera", "vision", "memory", "nlu", "dialogue"], config)
        ]
        for node in nodes:
            node.start()
        for node in nodes:
            assert wait_alive(client, ROBOT, node.component, timeout=60)
        errors: queue.Queue[protocol.ErrorEvent] = queue.Queue()
        said: queue.Queue[str] = queue.Queue()
        subscribers = [
            client.declare_subscriber(
                protocol.key(ROBOT, protocol.ERRORS),
                lambda s: errors.put(protocol.ErrorEvent.parse(s.payload.to_bytes())),
            ),
            client.declare_subscriber(
                protocol.key(ROBOT, protocol.SPEECH_OUT),
                lambda s: said.put(protocol.SpeechOut.parse(s.payload.to_bytes()).text),
            ),
        ]
        yield Robot(client, nodes, errors, said)
        for subscriber in subscribers:
            subscriber.undeclare()
        for node in reversed(nodes):
            node.close()


MB_TEXT = "x" * (1024 * 1024)
BAD_TOPIC_MESSAGES = [
    (protocol.VISION_OBJECTS, b'{"stamp": NaN, "objects": []}', "malformed"),
    (protocol.VISION_OBJECTS, protocol.dumps({"stamp": 1.0, "frame_id": MB_TEXT}), "too_large"),
    (protocol.VISION_OBJECTS, protocol.dumps({"stamp": 1.0, "objects": [{"track_id": 1}]}), "malformed"),
    (protocol.VISION_OBJECTS, protocol.dumps({"stamp": 1.0, "objects": [{"track_id": "one"}]}), "malformed"),
    (protocol.VISION_PROGRESS, b'{"request_id": 1, "collected": NaN, "needed": 3}', "malformed"),
    (protocol.VISION_PROGRESS, protocol.dumps({"request_id": 1, "pad": MB_TEXT}), "too_large"),
    (protocol.VISION_PROGRESS, protocol.dumps({"request_id": 1}), "malformed"),
    (protocol.VISION_PROGRESS, protocol.dumps({"request_id": [], "collected": 1, "needed": 2}), "malformed"),
    (protocol.VISION_OBJECTS, DEEP, "malformed"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("relative", "payload", "code"), BAD_TOPIC_MESSAGES)
def test_the_dialogue_refuses_bad_vision_messages_with_a_typed_error(
    robot: Robot, relative: str, payload: bytes, code: str
) -> None:
    """F5/F6: NaN, 1 MB, missing fields and wrong types used to be accepted or reported ``internal``."""
    assert robot.refusal(relative, payload).code == code


@pytest.mark.slow
def test_bad_error_events_are_dropped_without_an_echo(robot: Robot) -> None:
    for payload in (b'{"component": NaN}', protocol.dumps({"component": "nlu"}), DEEP):
        robot.client.put(robot.key(protocol.ERRORS), payload)
    robot.say("hello")
    assert robot.answer()
    assert all(e.key != protocol.ERRORS for e in list(robot.errors.queue))


@pytest.mark.slow
@pytest.mark.parametrize(
    "relative",
    [
        protocol.NLU_PARSE,
        protocol.MEMORY_LEARN,
        protocol.MEMORY_LABELS,
        protocol.VISION_COLLECT,
        protocol.CAMERA_SCENE,
    ],
)
def test_deep_nesting_is_malformed_on_every_queryable(robot: Robot, relative: str) -> None:
    """F6: 1500 levels of nesting used to give code ``internal`` (RecursionError)."""
    replies = list(robot.client.get(robot.key(relative), payload=DEEP, timeout=10))
    assert replies and replies[0].err is not None
    assert protocol.reply_error(replies[0].err.payload.to_bytes())[0] == "malformed"


@pytest.mark.slow
def test_nlu_refuses_text_beyond_ten_kib(robot: Robot) -> None:
    """F7: 10,241 characters used to be parsed."""
    with pytest.raises(RemoteError) as refused:
        call(robot.client, ROBOT, protocol.ParseRequest("a" * 10241), protocol.ParseReply, 10)
    assert refused.value.code == "too_large"


@pytest.mark.slow
def test_overflowing_features_cannot_take_over_recognition(robot: Robot) -> None:
    """F8: all-3e38 features were stored as all-zero weights and then recognised unknown views."""
    backbone = next(n for n in robot.nodes if n.component == "vision").backbone  # type: ignore[attr-defined]
    dim = 16
    huge = np.full((5, dim), 3e38, np.float32)
    message = protocol.dumps(
        {"label": "poison", "features": protocol.encode_array(huge), "backbone": backbone}
    )
    replies = list(robot.client.get(robot.key(protocol.MEMORY_LEARN), payload=message, timeout=30))
    assert replies and replies[0].err is not None
    assert protocol.reply_error(replies[0].err.payload.to_bytes())[0] == "malformed"
    labels = call(robot.client, ROBOT, protocol.LabelsRequest(), protocol.LabelsReply, 10).labels
    assert "poison" not in {info.label for info in labels}


@pytest.mark.slow
def test_one_collect_request_cannot_hold_vision(robot: Robot) -> None:
    """F9: a 120-s request for a track that does not exist used to occupy the only worker, and the
    next "what is this?" waited for it; now the request is answered at once and a newer one
    supersedes a running one."""
    with pytest.raises(RemoteError) as too_many:
        request(robot.client, robot.key(protocol.VISION_COLLECT), {"count": 200, "timeout_s": 120}, 10)
    assert too_many.value.code == "malformed"
    ghost = protocol.CollectRequest(99, 100, 120.0, "999999", wait_for_object=True)
    reply = call(robot.client, ROBOT, ghost, protocol.CollectReply, timeout=30)  # not 120 s
    assert reply.status == "no_object" and reply.views == 0

    held: list[protocol.CollectReply] = []
    started: queue.Queue[int] = queue.Queue()
    progress = robot.client.declare_subscriber(
        robot.key(protocol.VISION_PROGRESS),
        lambda s: started.put(protocol.CollectProgress.parse(s.payload.to_bytes()).request_id),
    )
    waiting = protocol.CollectRequest(100, 100, 120.0, None, wait_for_object=True)  # the bare table
    hostile = threading.Thread(
        target=lambda: held.append(call(robot.client, ROBOT, waiting, protocol.CollectReply, 130))
    )
    hostile.start()
    while started.get(timeout=30) != 100:  # vision holds the hostile request
        pass
    progress.undeclare()
    user = protocol.CollectRequest(101, 5, 20.0)  # what the dialogue asks for "what is this?"
    answer = call(robot.client, ROBOT, user, protocol.CollectReply, timeout=60)
    assert answer.request_id == 101 and answer.status == "no_object"
    hostile.join(timeout=60)
    assert held and held[0].status == "failed"  # superseded, long before its 120 s


@pytest.mark.slow
def test_a_spoofed_liveliness_token_is_no_outage(robot: Robot) -> None:
    """F10: declaring and undeclaring a copy of alive/memory made the robot say its memory was down."""
    events: queue.Queue[tuple[str, bool]] = queue.Queue()
    watch = watch_alive(robot.client, ROBOT, lambda component, up: events.put((component, up)))
    try:
        robot.client.liveliness().declare_token(protocol.alive_key(ROBOT, "memory")).undeclare()
        robot.client.liveliness().declare_token(protocol.alive_key(ROBOT, "probe")).undeclare()
        seen: list[tuple[str, bool]] = []
        while ("probe", False) not in seen:  # events come in order: memory's would come before
            seen.append(events.get(timeout=20))
        assert ("memory", False) not in seen
    finally:
        watch.undeclare()
    robot.say("what do you know?")
    lines = robot.answer()
    assert not any("not working" in line for line in lines), lines


@pytest.mark.slow
def test_a_real_outage_is_still_reported(robot: Robot) -> None:
    """The other half of the rule: when the last token of a component goes, it is down."""
    events: queue.Queue[tuple[str, bool]] = queue.Queue()
    watch = watch_alive(robot.client, ROBOT, lambda component, up: events.put((component, up)))
    try:
        robot.client.liveliness().declare_token(protocol.alive_key(ROBOT, "lonely")).undeclare()
        seen: list[tuple[str, bool]] = []
        while ("lonely", False) not in seen:
            seen.append(events.get(timeout=20))
        assert ("lonely", True) in seen
    finally:
        watch.undeclare()
