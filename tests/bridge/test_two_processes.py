"""Two real Zenoh sessions in two processes on loopback: speech/in → echo node → speech/out.

The service's stderr goes to a file, not a pipe: a pipe nobody reads fills up with the service's log and
blocks it mid-write, so under load it could not exit when told to. Teardown waits for the exit with a
time-out and kills a service that missed it, so no test leaves a process behind (issue 17).
"""

from __future__ import annotations

import json
import queue
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import numpy as np
import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import watch_alive
from vision.frame import decode_header
from vision.recording import SessionReader

pytestmark = pytest.mark.slow  # the nodes run in subprocesses
ROBOT = "testbot"
EXIT_TIMEOUT_S = 60.0  # a loaded machine takes seconds to unwind Zenoh and Python; a hung service, forever
ANSWER_S = 60.0  # the echo answers in milliseconds; this is how long a loaded machine may take


def _stop(proc: subprocess.Popen[bytes], log: IO[bytes], sig: int = signal.SIGTERM) -> str:
    """Send ``sig`` and wait for the exit; a service still running after ``EXIT_TIMEOUT_S`` is killed
    (and reaped) and the test fails. Returns the service's stderr for the assertions' messages."""
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        proc.wait(timeout=EXIT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=EXIT_TIMEOUT_S)
        raise AssertionError(f"killed: no exit {EXIT_TIMEOUT_S:g} s after signal {sig}") from None
    finally:
        log.flush()
        log.seek(0)
    return log.read().decode(errors="replace")


@pytest.fixture
def echo_process(free_port: int, tmp_path: Path) -> Iterator[str]:
    endpoint = f"tcp/127.0.0.1:{free_port}"
    log = (tmp_path / "echo.stderr").open("w+b")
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
        stderr=log,
    )
    try:
        yield endpoint
    finally:
        try:
            err = _stop(proc, log)
        finally:
            log.close()
    assert proc.returncode == 0, err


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
        assert alive.get(timeout=90) == ("echo", True)  # a loaded machine starts Python slowly
        speech_in = protocol.key(ROBOT, protocol.SPEECH_IN)

        session.put(speech_in, b"{not json")
        error = errors.get(timeout=ANSWER_S)
        assert error["component"] == "echo" and error["error"]["code"] == "malformed"

        session.put(speech_in, protocol.dumps({"text": 42}))
        assert errors.get(timeout=ANSWER_S)["error"]["code"] == "malformed"

        said = protocol.SpeechIn(text="What is this?", stamp=time.time())
        session.put(speech_in, protocol.dumps(said.to_json()))
        assert heard.get(timeout=ANSWER_S)["text"] == "You said: What is this?"
        assert heard.empty() and errors.empty()


def test_serve_records_what_a_compressed_low_resolution_camera_publishes(tmp_path: Path) -> None:
    """``serve --record``: the camera's 320x240 JPEG+PNG frames land in MCAP, and decode again."""
    recording = tmp_path / "served.mcap"
    command = [
        *(sys.executable, "-m", "bridge.cli", "serve", "--nodes", "camera", "--scene", "synthetic:mug"),
        *("--rate", "10", "--camera-downscale", "2", "--camera-compressed", "--record", str(recording)),
    ]
    with (tmp_path / "serve.stderr").open("w+b") as log:
        proc = subprocess.Popen(command, stderr=log)
        try:
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and _size(recording) < 400_000:  # a few compressed frames
                time.sleep(0.5)
                if proc.poll() is not None:
                    break
            ended_early = proc.poll()
        finally:
            err = _stop(proc, log, signal.SIGINT)
    assert ended_early is None, f"the service ended by itself (status {ended_early}): {err}"
    assert proc.returncode == 0, err
    frames = list(SessionReader(recording).records({"camera/rgbd"}))
    assert len(frames) >= 2
    header = decode_header(frames[0].payload)
    assert (header["width"], header["height"], header["color_encoding"], header["depth_encoding"]) == (
        320,
        240,
        "jpeg",
        "png",
    )
    frame = frames[0].frame()
    assert frame.intrinsics.fx == 262.5 and np.isfinite(frame.depth).mean() > 0.5


def _size(path: Path) -> int:
    return path.stat().st_size if path.exists() else 0
