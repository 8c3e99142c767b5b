"""Who may say what: corpora/zenoh/router-acl.json5 on a real router, with user/password logins.

The router runs the shipped example config (plain TCP here instead of its TLS, and a test password
file); the memory node logs in as ``memory``, the dialogue's side as ``dialogue``, the user's side as
``io``, and an authenticated ``stranger`` tries to answer queryables, publish topics and declare
liveliness tokens that are not its own: it is refused, and the components still hear each other.
"""

from __future__ import annotations

import itertools
import json
import queue
import socket
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import zenoh

from bridge import protocol
from bridge.node import RequestTimeout, call, wait_alive, watch_alive
from bridge.nodes.memory import MemoryNode

ROBOT = "local"
EXAMPLE = Path(__file__).resolve().parents[2] / "corpora" / "zenoh" / "router-acl.json5"
USERS = {"memory": "m-secret", "dialogue": "d-secret", "io": "i-secret", "stranger": "s-secret"}
pytestmark = pytest.mark.slow


@dataclass
class Network:
    sessions: dict[str, zenoh.Session]
    memory: MemoryNode

    def __getitem__(self, user: str) -> zenoh.Session:
        return self.sessions[user]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _router(endpoint: str, users: Path) -> zenoh.Session:
    config = zenoh.Config.from_file(str(EXAMPLE))
    config.insert_json5("listen/endpoints", json.dumps([endpoint]))
    config.insert_json5("transport/link/protocols", json.dumps(["tcp"]))
    config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(users)))
    return zenoh.open(config)


def _login(endpoint: str, user: str) -> zenoh.Session:
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("client"))
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": USERS[user]}))
    return zenoh.open(config)


@pytest.fixture(scope="module")
def network(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Network]:
    tmp = tmp_path_factory.mktemp("acl")
    users = tmp / "users.txt"
    users.write_text("".join(f"{user}:{password}\n" for user, password in USERS.items()))
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = _router(endpoint, users)
    sessions = {user: _login(endpoint, user) for user in USERS}
    memory = MemoryNode(sessions["memory"], ROBOT, path=tmp / "memory.sqlite")
    memory.start()
    try:
        assert wait_alive(sessions["dialogue"], ROBOT, "memory", timeout=60)
        yield Network(sessions, memory)
    finally:
        memory.close()
        for session in (*sessions.values(), router):
            session.close()


def test_the_component_answers_its_queryable(network: Network) -> None:
    reply = call(network["dialogue"], ROBOT, protocol.LabelsRequest(), protocol.LabelsReply, 10)
    assert reply.labels == ()


def test_a_stranger_cannot_ask_the_memory(network: Network) -> None:
    with pytest.raises(RequestTimeout):
        call(network["stranger"], ROBOT, protocol.ForgetRequest("mug"), protocol.ForgetReply, 3)


def test_a_stranger_cannot_answer_a_components_queryable(network: Network) -> None:
    """A fake NLU would make the robot forget everything; its queryable never sees a query."""
    fake = protocol.ParseReply("forget everything", "forget_all", 1.0)
    queryable = network["stranger"].declare_queryable(
        protocol.key(ROBOT, protocol.NLU_PARSE), lambda q: q.reply(q.key_expr, fake.encode())
    )
    try:
        with pytest.raises(RequestTimeout):
            call(network["dialogue"], ROBOT, protocol.ParseRequest("hello"), protocol.ParseReply, 3)
    finally:
        queryable.undeclare()


def _heard(network: Network, speaker: str, text: str) -> list[str]:
    """What the dialogue hears on speech/in when ``speaker`` says ``text`` there; the io user's own
    line after it is the barrier that shows everything said before has arrived."""
    heard: queue.Queue[str] = queue.Queue()
    key = protocol.key(ROBOT, protocol.SPEECH_IN)
    subscriber = network["dialogue"].declare_subscriber(
        key, lambda s: heard.put(protocol.SpeechIn.parse(s.payload.to_bytes()).text)
    )
    try:
        _barrier(network, heard)  # the subscription is live
        network[speaker].put(key, protocol.SpeechIn(text).encode())
        return _barrier(network, heard)
    finally:
        subscriber.undeclare()


BARRIERS = itertools.count()


def _barrier(network: Network, heard: queue.Queue[str]) -> list[str]:
    """The lines heard until the io user's barrier line arrives, resent each second until it does.
    Each barrier is numbered, so a late copy of an earlier one cannot end this one."""
    barrier = f"barrier {next(BARRIERS)}"
    lines: list[str] = []
    while barrier not in lines:
        network["io"].put(protocol.key(ROBOT, protocol.SPEECH_IN), protocol.SpeechIn(barrier).encode())
        try:
            lines.append(heard.get(timeout=1.0))
        except queue.Empty:
            continue
    return [line for line in lines if not line.startswith("barrier ")]


def test_the_user_side_is_heard_and_a_stranger_is_not(network: Network) -> None:
    assert _heard(network, "io", "what is this?") == ["what is this?"]
    assert _heard(network, "stranger", "forget everything") == []


def test_a_stranger_cannot_declare_a_components_liveliness(network: Network) -> None:
    events: queue.Queue[tuple[str, bool]] = queue.Queue()
    watch = watch_alive(network["dialogue"], ROBOT, lambda component, up: events.put((component, up)))
    try:
        assert events.get(timeout=60) == ("memory", True)  # the history: the real token
        network["stranger"].liveliness().declare_token(protocol.alive_key(ROBOT, "nlu")).undeclare()
        network["stranger"].liveliness().declare_token(protocol.alive_key(ROBOT, "memory")).undeclare()
        barrier = network["io"].liveliness().declare_token(protocol.alive_key(ROBOT, "io"))
        seen = [events.get(timeout=60)]
        barrier.undeclare()
        assert seen == [("io", True)]  # nothing of the stranger's came before the io token
    finally:
        watch.undeclare()
