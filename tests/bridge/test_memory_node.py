"""The learner node over Zenoh: the memory/* contract, error replies, and surviving kill -9."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import RemoteError, request, wait_alive

pytestmark = pytest.mark.slow  # every test here starts processes

ROBOT = "memtest"
BACKBONE = "test-backbone@0123"
SERVE = [sys.executable, "-m", "bridge.cli", "-v", "serve", "--nodes", "memory"]
# The same service, but a showing of "cup" stops inside its transaction (rows written, not committed)
# and leaves a marker file: the test kills the node exactly there.
HANGING_SERVE = [
    sys.executable,
    "-c",
    """
import sys, time
from pathlib import Path
import gwr.memory as gm
marker, argv = Path(sys.argv[1]), sys.argv[2:]
original = gm.PerceptualMemory._write_network
def write_then_hang(self, db, label):
    original(self, db, label)
    if label == "cup":
        marker.touch()
        time.sleep(120)
gm.PerceptualMemory._write_network = write_then_hang
from bridge.cli import main
sys.exit(main(argv))
""",
]


def features(seed: int, centre: float, n: int = 30, dim: int = 64) -> dict:
    rng = np.random.default_rng(seed)
    return protocol.encode_array(centre + 0.05 * rng.standard_normal((n, dim)).astype(np.float32))


def ask(session: zenoh.Session, relative: str, payload: dict, timeout: float = 60.0) -> dict:
    return request(session, protocol.key(ROBOT, relative), payload, timeout)


class MemoryProcess:
    """``apprentice serve --nodes memory`` in a subprocess, so it can be killed for real."""

    def __init__(self, path: Path, endpoint: str) -> None:
        self.path, self.endpoint = path, endpoint
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self, client: zenoh.Session, command: list[str] = SERVE) -> None:
        self.proc = subprocess.Popen(
            [*command, "--memory", str(self.path), "--connect", self.endpoint, "--robot", ROBOT],
            stderr=subprocess.PIPE,
        )
        assert wait_alive(client, ROBOT, "memory", timeout=300), "memory node did not come up"

    def kill(self) -> None:
        assert self.proc is not None
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> str:
        """Stop the node; its log, for the test report."""
        assert self.proc is not None
        if self.proc.poll() is None:
            self.proc.terminate()
        _, err = self.proc.communicate(timeout=10)
        return err.decode(errors="replace")


@pytest.fixture(scope="module")
def client() -> Iterator[tuple[zenoh.Session, str]]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    with zenoh.open(ZenohSettings(listen=[endpoint], robot=ROBOT).to_zenoh()) as session:
        yield session, endpoint


@pytest.fixture
def memory(client: tuple[zenoh.Session, str], tmp_path: Path) -> Iterator[MemoryProcess]:
    process = MemoryProcess(tmp_path / "memory.sqlite", client[1])
    process.start(client[0])
    yield process
    print(process.stop())


def test_learn_recognise_forget_over_zenoh(client: tuple[zenoh.Session, str], memory: MemoryProcess) -> None:
    session = client[0]
    learned = ask(
        session, protocol.MEMORY_LEARN, {"label": "mug", "features": features(1, 0.0), "backbone": BACKBONE}
    )
    assert learned["label"] == "mug" and learned["created"] and learned["views"] == 30
    ask(session, protocol.MEMORY_LEARN, {"label": "bowl", "features": features(2, 1.0), "backbone": BACKBONE})

    answer = ask(
        session, protocol.MEMORY_RECOGNIZE, {"features": features(3, 1.0, n=5), "backbone": BACKBONE}
    )
    assert answer["best"] == "bowl" and answer["ranking"][0]["label"] == "bowl"

    ask(session, protocol.MEMORY_ALIAS, {"alias": "dish", "label": "bowl"})
    labels = {item["label"]: item for item in ask(session, protocol.MEMORY_LABELS, {})["labels"]}
    assert set(labels) == {"mug", "bowl"} and labels["bowl"]["aliases"] == ["dish"]

    assert ask(session, protocol.MEMORY_FORGET, {"label": "mug"})["forgotten"] is True
    assert ask(session, protocol.MEMORY_FORGET, {"label": "mug"})["forgotten"] is False
    assert [item["label"] for item in ask(session, protocol.MEMORY_LABELS, {})["labels"]] == ["bowl"]


BAD_LEARNING_REQUESTS = [
    ({"label": "mug", "features": features(1, 0.0), "backbone": "another@9"}, "backbone_mismatch"),
    ({"label": "", "features": features(1, 0.0), "backbone": BACKBONE}, "malformed"),
    (
        {
            "label": "mug",
            "features": {"dtype": "float32", "shape": [2, 2], "data": "AAAA"},
            "backbone": BACKBONE,
        },
        "malformed",
    ),
    ({"label": "mug", "features": features(1, 0.0, dim=8), "backbone": BACKBONE}, "malformed"),
    ({"label": "mug"}, "malformed"),
]


def test_bad_learning_requests_get_error_replies(
    client: tuple[zenoh.Session, str], memory: MemoryProcess
) -> None:
    session = client[0]
    ask(session, protocol.MEMORY_LEARN, {"label": "mug", "features": features(1, 0.0), "backbone": BACKBONE})
    for payload, code in BAD_LEARNING_REQUESTS:
        with pytest.raises(RemoteError) as error:
            ask(session, protocol.MEMORY_LEARN, payload)
        assert error.value.code == code, payload
    assert [item["label"] for item in ask(session, protocol.MEMORY_LABELS, {})["labels"]] == ["mug"]


def test_kill_during_learning_keeps_earlier_knowledge(
    client: tuple[zenoh.Session, str], memory: MemoryProcess, tmp_path: Path
) -> None:
    session = client[0]
    memory.stop()
    marker = tmp_path / "inside-the-cup-transaction"
    memory.start(session, [*HANGING_SERVE, str(marker), *SERVE[3:]])
    for i, label in enumerate(["mug", "bowl"]):
        ask(
            session,
            protocol.MEMORY_LEARN,
            {"label": label, "features": features(i, float(i)), "backbone": BACKBONE},
        )
    cup = {"label": "cup", "features": features(7, 2.0), "backbone": BACKBONE}
    session.get(protocol.key(ROBOT, protocol.MEMORY_LEARN), payload=protocol.dumps(cup), timeout=30)
    deadline = time.monotonic() + 60
    while not marker.exists():
        assert time.monotonic() < deadline, "the cup episode never reached its transaction"
        time.sleep(0.05)
    memory.kill()  # the cup's rows are written, its transaction is not committed

    memory.start(session)
    labels = {item["label"] for item in ask(session, protocol.MEMORY_LABELS, {})["labels"]}
    assert labels == {"mug", "bowl"}
    repeated = ask(
        session, protocol.MEMORY_LEARN, {"label": "cup", "features": features(8, 2.0), "backbone": BACKBONE}
    )
    assert repeated["label"] == "cup" and repeated["created"]
