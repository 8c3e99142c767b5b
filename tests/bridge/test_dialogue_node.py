"""The dialogue node over Zenoh: typed utterances in, answers out, and a component killed and restarted."""

from __future__ import annotations

import queue
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import wait_alive
from bridge.nodes.dialogue import DialogueNode
from bridge.nodes.nlu import NLUNode
from nlu import NLUConfig

ROBOT = "dialoguetest"
pytestmark = pytest.mark.slow  # the memory node runs in a subprocess
SERVE_MEMORY = [sys.executable, "-m", "bridge.cli", "serve", "--nodes", "memory"]


class Robot:
    """A dialogue and an NLU node in this process; the memory node in a subprocess that can be killed."""

    def __init__(self, session: zenoh.Session, endpoint: str, memory: Path) -> None:
        self.session, self.endpoint, self.memory = session, endpoint, memory
        self.heard: queue.Queue[str] = queue.Queue()
        session.declare_subscriber(
            protocol.key(ROBOT, protocol.SPEECH_OUT),
            lambda s: self.heard.put(protocol.SpeechOut.parse(s.payload.to_bytes()).text),
        )
        self.proc: subprocess.Popen[bytes] | None = None

    def start_memory(self) -> None:
        self.proc = subprocess.Popen(
            [*SERVE_MEMORY, "--memory", str(self.memory), "--connect", self.endpoint, "--robot", ROBOT],
            stderr=subprocess.DEVNULL,
        )
        assert wait_alive(self.session, ROBOT, "memory", timeout=300)  # a process on a loaded machine

    def kill_memory(self) -> None:
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def say(self, text: str) -> None:
        message = protocol.SpeechIn(text, stamp=time.time())
        self.session.put(protocol.key(ROBOT, protocol.SPEECH_IN), message.encode())

    def next_line(self, timeout: float = 120.0) -> str:
        return self.heard.get(timeout=timeout)


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Robot]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    tmp_path = tmp_path_factory.mktemp("dialogue-node")
    with zenoh.open(ZenohSettings(listen=[endpoint], robot=ROBOT).to_zenoh()) as session:
        nodes = [NLUNode(session, ROBOT, config=NLUConfig(backend="builtin")), DialogueNode(session, ROBOT)]
        for node in nodes:
            node.start()
        robot = Robot(session, endpoint, tmp_path / "memory.sqlite")
        robot.start_memory()
        yield robot
        if robot.proc is not None and robot.proc.poll() is None:
            robot.proc.terminate()
            robot.proc.wait(timeout=10)
        for node in reversed(nodes):
            node.close()


def test_malformed_utterances_do_not_stop_the_dialogue(robot: Robot) -> None:
    robot.session.put(protocol.key(ROBOT, protocol.SPEECH_IN), b"\xff\xfe not json")
    robot.session.put(
        protocol.key(ROBOT, protocol.SPEECH_IN), protocol.dumps({"text": "hi", "source": "telepathy"})
    )
    robot.say("")
    robot.say("hello")
    lines = [robot.next_line()]
    while not lines[-1].startswith("Hello"):
        lines.append(robot.next_line())
    assert all(isinstance(line, str) and line for line in lines)


def test_typed_conversation_and_a_killed_component(robot: Robot) -> None:
    robot.say("hello")
    assert robot.next_line().startswith("Hello")
    robot.say("what objects do you know?")
    assert robot.next_line() == "I don't know any objects yet."

    robot.kill_memory()
    assert robot.next_line() == "My memory is not working right now."
    robot.say("what objects do you know?")
    assert robot.next_line() == "Sorry, I can't do that right now: my memory is not working."

    robot.start_memory()
    assert robot.next_line() == "My memory is working again."
    robot.say("what objects do you know?")
    assert robot.next_line() == "I don't know any objects yet."
