"""Two real Zenoh sessions in two processes on loopback: speech/in → echo node → speech/out."""

from __future__ import annotations

import json
import queue
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import watch_alive

ROBOT = "testbot"


@pytest.fixture
def echo_process(free_port: int) -> Iterator[str]:
    endpoint = f"tcp/127.0.0.1:{free_port}"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "bridge.cli",
            "serve",
            "--nodes",
            "echo",
            "--listen",
            endpoint,
            "--robot",
            ROBOT,
        ],
        stderr=subprocess.PIPE,
    )
    yield endpoint
    proc.terminate()
    _, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err.decode()


def test_echo_across_processes_survives_malformed_payload(echo_process: str) -> None:
    settings = ZenohSettings(listen=[], connect=[echo_process], robot=ROBOT)
    heard: queue.Queue[dict] = queue.Queue()
    errors: queue.Queue[dict] = queue.Queue()
    alive: queue.Queue[tuple[str, bool]] = queue.Queue()
    with zenoh.open(settings.to_zenoh()) as session:
        session.declare_subscriber(
            protocol.key(ROBOT, protocol.SPEECH_OUT), lambda s: heard.put(json.loads(s.payload.to_bytes()))
        )
        session.declare_subscriber(
            protocol.key(ROBOT, protocol.ERRORS), lambda s: errors.put(json.loads(s.payload.to_bytes()))
        )
        watch_alive(session, ROBOT, lambda component, up: alive.put((component, up)))
        assert alive.get(timeout=20) == ("echo", True)
        speech_in = protocol.key(ROBOT, protocol.SPEECH_IN)

        session.put(speech_in, b"{not json")
        error = errors.get(timeout=10)
        assert error["component"] == "echo" and error["error"]["code"] == "malformed"

        session.put(speech_in, protocol.dumps({"text": 42}))
        assert errors.get(timeout=10)["error"]["code"] == "malformed"

        said = protocol.SpeechIn(text="What is this?", stamp=time.time())
        session.put(speech_in, protocol.dumps(said.to_json()))
        assert heard.get(timeout=10)["text"] == "You said: What is this?"
        assert heard.empty() and errors.empty()
