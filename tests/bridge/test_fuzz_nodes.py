"""Malformed, truncated, oversized and wrong-type messages on every key expression: no node dies."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bridge import protocol
from bridge.node import Node, request, wait_alive
from bridge.service import ServiceConfig, factories
from bridge.world import open_loopback_pair
from nlu import NLUConfig

ROBOT = "local"
TOPICS = [
    protocol.SPEECH_IN,
    protocol.CAMERA_RGBD,
    protocol.VISION_CANCEL,
    protocol.VISION_OBJECTS,
    protocol.VISION_PROGRESS,
]
QUERYABLES = [
    protocol.NLU_PARSE,
    protocol.MEMORY_LEARN,
    protocol.MEMORY_RECOGNIZE,
    protocol.MEMORY_FORGET,
    protocol.MEMORY_LABELS,
    protocol.MEMORY_ALIAS,
    protocol.VISION_COLLECT,
    protocol.CAMERA_SCENE,
]
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=50),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=10), inner, max_size=4),
    max_leaves=12,
)
FIELDS = [
    "text",
    "label",
    "alias",
    "features",
    "backbone",
    "count",
    "timeout_s",
    "scene",
    "request_id",
    "source",
]
PAYLOADS = st.one_of(
    st.binary(max_size=300),
    JSON_VALUES.map(lambda v: json.dumps(v).encode()),
    st.dictionaries(st.sampled_from(FIELDS), JSON_VALUES, max_size=4).map(lambda d: json.dumps(d).encode()),
    st.binary(max_size=64).map(lambda tail: b"APRGBD01" + tail),  # a truncated frame
    st.integers(1, 3000).map(lambda n: b'{"text":' + b"[" * n + b"]" * n + b"}"),  # deep nesting (F6)
)


ERRORS: list[protocol.ErrorEvent] = []  # every event the nodes reported while being fuzzed


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[zenoh.Session]:
    memory = Path(tmp_path_factory.mktemp("fuzz")) / "memory.sqlite"
    config = ServiceConfig(
        scene="synthetic:empty",
        nlu=NLUConfig(backend="builtin"),
        memory=memory,
        features="handmade",
        similarity=False,
    )
    with open_loopback_pair() as (server, client):
        nodes: list[Node] = [
            f(server, ROBOT) for f in factories(["camera", "vision", "memory", "nlu", "dialogue"], config)
        ]
        for node in nodes:
            node.start()
        for node in nodes:
            assert wait_alive(client, ROBOT, node.component, timeout=60)
        reported = client.declare_subscriber(
            protocol.key(ROBOT, protocol.ERRORS),
            lambda s: ERRORS.append(protocol.ErrorEvent.parse(s.payload.to_bytes())),
        )
        yield client
        reported.undeclare()
        for node in reversed(nodes):
            node.close()


def alive(client: zenoh.Session) -> None:
    """Every node still answers a good request."""
    assert request(client, protocol.key(ROBOT, protocol.NLU_PARSE), {"text": "what is this"}, 10)["intent"]
    assert "labels" in request(client, protocol.key(ROBOT, protocol.MEMORY_LABELS), {}, 10)
    request(client, protocol.key(ROBOT, protocol.CAMERA_SCENE), {"scene": "synthetic:empty"}, 30)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(relative=st.sampled_from(TOPICS + QUERYABLES), payload=PAYLOADS)
def test_no_message_kills_a_node(robot: zenoh.Session, relative: str, payload: bytes) -> None:
    key = protocol.key(ROBOT, relative)
    if relative in QUERYABLES:
        for reply in robot.get(key, payload=payload, timeout=10):
            assert reply.ok is not None or reply.err is not None
            if reply.err is not None:  # a typed refusal, never a handler failing on the payload
                assert protocol.reply_error(reply.err.payload.to_bytes())[0] != "internal"
    else:
        robot.put(key, payload)


def test_every_node_survived_the_fuzzing(robot: zenoh.Session) -> None:
    oversized = b"{" + b" " * (protocol.MAX_SIZE[protocol.NLU_PARSE] + 10) + b"}"
    replies = list(robot.get(protocol.key(ROBOT, protocol.NLU_PARSE), payload=oversized, timeout=10))
    assert replies and replies[0].err is not None
    assert b"too_large" in replies[0].err.payload.to_bytes()
    alive(robot)
    # every dropped message was a typed refusal, never a handler failing on it (F5/F6)
    assert not [e for e in ERRORS if e.code == "internal"]
