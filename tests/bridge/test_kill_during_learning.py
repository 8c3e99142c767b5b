"""Kill -9 a node during a learning episode: the others go on, the user is told, what was learned
before stays, and after the node restarts the episode can be repeated.

Every component runs as ``apprentice serve --nodes X`` in its own process (camera, vision, NLU,
memory), the dialogue node in this one, which is also the Zenoh router the others connect to; the
user speaks on ``speech/in`` as the typed console does.

Every wait is on something observed (a line heard, a view counted, a token, the dialogue node idle
in its idle state) with a deadline far beyond what a loaded machine needs: the machine's load changes
how long the test takes, not what it checks.
"""

from __future__ import annotations

import json
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import request, wait_alive
from bridge.nodes.dialogue import DialogueNode
from dialogue.config import DialogueConfig
from dialogue.states import IDLE

pytestmark = pytest.mark.slow  # every test here starts processes

ROBOT = "killtest"
SERVE = [sys.executable, "-m", "bridge.cli", "serve", "--robot", ROBOT]
DOWN = "Sorry, I can't do that right now: my {} is not working."
LINE_S = 120.0  # the longest wait for one line, a view or a settled robot (seconds, on a busy CI: far less)
START_S = 300.0  # a component's process up (the vision backbone loads in 10-80 s on 2 busy cores)
EXIT_S = 60.0
# 30 views within the cap of a collection's time-out, however slowly a loaded vision process runs.
CONFIG = DialogueConfig(views_timeout_s=120.0)
OPTIONS = {
    "camera": ["--scene", "synthetic:empty", "--rate", "10"],
    "vision": [],
    "nlu": ["--nlu", "builtin"],
    "memory": [],
}


class Robot:
    """The robot's components, one process each, and a user who talks to its dialogue node."""

    def __init__(self, session: zenoh.Session, endpoint: str, memory: Path, dialogue: DialogueNode) -> None:
        self.session, self.endpoint, self.memory, self.dialogue = session, endpoint, memory, dialogue
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.heard: queue.Queue[str] = queue.Queue()
        self.lines = 0  # lines heard so far, to compare with what the dialogue node has said
        self.lines_came = threading.Condition()
        self.collected: queue.Queue[int] = queue.Queue()
        session.declare_subscriber(protocol.key(ROBOT, protocol.SPEECH_OUT), self._heard)
        session.declare_subscriber(
            protocol.key(ROBOT, protocol.VISION_PROGRESS),
            lambda s: self.collected.put(int(json.loads(s.payload.to_bytes())["collected"])),
        )

    def _heard(self, sample: zenoh.Sample) -> None:
        self.heard.put(json.loads(sample.payload.to_bytes())["text"])
        with self.lines_came:
            self.lines += 1
            self.lines_came.notify_all()

    def start(self, component: str) -> None:
        extra = ["--memory", str(self.memory)] if component == "memory" else []
        command = [*SERVE, "--nodes", component, "--connect", self.endpoint, *OPTIONS[component], *extra]
        self.procs[component] = subprocess.Popen(command, stderr=subprocess.DEVNULL)
        assert wait_alive(self.session, ROBOT, component, timeout=START_S), f"{component} did not come up"

    def kill(self, component: str) -> None:
        proc = self.procs.pop(component)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=EXIT_S)

    def show(self, scene: str) -> None:
        request(self.session, protocol.key(ROBOT, protocol.CAMERA_SCENE), {"scene": scene}, 60.0)

    def say(self, text: str) -> None:
        message = protocol.SpeechIn(text, stamp=time.time())
        self.session.put(protocol.key(ROBOT, protocol.SPEECH_IN), protocol.dumps(message.to_json()))

    def hear(self, *expected: str, timeout: float = LINE_S, skipping: int = 0) -> None:
        """The robot says one of ``expected`` next (after at most ``skipping`` other lines)."""
        lines = []
        for _ in range(skipping + 1):
            lines.append(self.heard.get(timeout=timeout))
            if lines[-1] in expected:
                return
        raise AssertionError(f"expected {expected}, heard {lines}")

    def views_collected(self, count: int, timeout: float = LINE_S) -> None:
        deadline = time.monotonic() + timeout
        while self.collected.get(timeout=max(0.1, deadline - time.monotonic())) < count:
            pass

    def labels(self) -> list[str]:
        reply = request(self.session, protocol.key(ROBOT, protocol.MEMORY_LABELS), {}, 30.0)
        return sorted(item["label"] for item in reply["labels"])

    def teach(self, label: str) -> None:
        self.say(f"This is a {label}.")
        self.hear(f"Did you say {label}?")
        self.say("Yes.")
        self.hear(f"Ok, could you show me the {label}?")
        finished = f"I finished learning the {label}."
        line = self.heard.get(timeout=LINE_S)
        if line.startswith("I thought this was the") and line.endswith(f"Is it really a {label}?"):
            self.say("Yes.")  # the robot took it for the other known object: the teacher insists
            self.hear(finished)
        else:
            assert line == finished, f"expected {finished!r}, heard {line!r}"

    def settled(self) -> None:
        """Until the robot has finished (the dialogue node idle in its idle state: a question left
        unanswered has timed out) and every line it said has been heard; those lines are dropped, so
        what follows starts afresh."""
        deadline = time.monotonic() + LINE_S
        while not (self.dialogue.wait_idle(LINE_S) and self._state() == IDLE):
            assert time.monotonic() < deadline, f"the robot did not settle (state {self._state()})"
            time.sleep(0.1)  # idle, but a question waits for its answer or its time-out
        with self.lines_came:
            said = self.dialogue.said
            assert self.lines_came.wait_for(lambda: self.lines >= said, LINE_S), "lines said, not heard"
        while not self.heard.empty():
            self.heard.get_nowait()

    def _state(self) -> str:
        assert self.dialogue.manager is not None
        return str(self.dialogue.manager.state)

    def close(self) -> None:
        for proc in self.procs.values():
            proc.terminate()
        for proc in self.procs.values():
            proc.wait(timeout=EXIT_S)


@pytest.fixture(scope="module")
def robot(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Robot]:
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    memory = tmp_path_factory.mktemp("kill") / "memory.sqlite"
    # This process is the router the others connect to (peers do not route between other peers).
    with zenoh.open(ZenohSettings(mode="router", listen=[endpoint], robot=ROBOT).to_zenoh()) as session:
        dialogue = DialogueNode(session, ROBOT, config=CONFIG)
        robot = Robot(session, endpoint, memory, dialogue)
        try:
            for component in OPTIONS:
                robot.start(component)
            dialogue.start()
            robot.show("synthetic:banana")
            robot.teach("banana")
            yield robot
        finally:
            dialogue.close()
            robot.close()


def test_vision_killed_while_collecting_views(robot: Robot) -> None:
    robot.show("synthetic:mug")
    robot.say("This is a mug.")
    robot.hear("Did you say mug?")
    robot.say("Yes.")
    robot.hear("Ok, could you show me the mug?")
    robot.views_collected(3)
    robot.kill("vision")
    # Whichever the manager learns first: the collection failing, or vision's liveliness going.
    robot.hear("My vision is not working right now.", DOWN.format("vision"))
    assert robot.labels() == ["banana"]  # nothing of the broken episode, everything before it

    robot.start("vision")
    robot.hear("My vision is working again.", skipping=2)
    robot.settled()
    robot.teach("mug")
    assert robot.labels() == ["banana", "mug"]


def test_nlu_killed_while_the_robot_waits_for_an_answer(robot: Robot) -> None:
    robot.show("synthetic:cup")
    robot.settled()
    robot.say("This is a cup.")
    robot.hear("Did you say cup?")
    robot.kill("nlu")
    robot.hear("My language understanding is not working right now.")
    robot.say("Yes.")
    robot.hear(DOWN.format("language understanding"))

    robot.start("nlu")
    robot.hear("My language understanding is working again.", skipping=2)
    robot.settled()
    robot.teach("cup")  # said again from the start: the unanswered question has timed out
    assert "cup" in robot.labels()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
