"""Bad files handed to the robot: damaged recordings (issue 17, F1/F2) and damaged memories (F3/F4).

Each case reproduces a finding of the independent probe: the file must be refused with one clear,
typed error (and a non-zero exit from the command line), never replayed as a pass, never a traceback.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from bridge.replay import BadRecordingError, check_recording
from tests.bridge.test_replay import write_session

SHIPPED = Path(__file__).resolve().parents[2] / "corpora" / "recordings" / "teach-three.mcap"
MAGIC = b"\x89MCAP0\r\n"


@pytest.fixture
def good(tmp_path: Path) -> Path:
    path = tmp_path / "good.mcap"
    write_session(path)
    return path


def _damaged(tmp_path: Path, good: Path, kind: str) -> Path:
    data = bytearray(good.read_bytes())
    path = tmp_path / f"{kind}.mcap"
    if kind == "empty":
        data = bytearray()
    elif kind == "garbage":
        data = bytearray(b"this is not a recording\n" * 100)
    elif kind == "magic-only":
        data = bytearray(MAGIC)
    elif kind == "truncated":
        data = data[: len(data) // 2]
    elif kind == "corrupted-chunk":
        n = len(data)
        data[n // 4 : n // 2] = b"\xaa" * (n // 2 - n // 4)
    path.write_bytes(bytes(data))
    return path


def test_a_good_recording_passes_the_check(good: Path) -> None:
    assert check_recording(good) == 8  # 4 frames, 2 utterances, 2 answers


@pytest.mark.parametrize(
    ("kind", "says"),
    [
        ("empty", "empty"),
        ("garbage", "not an MCAP"),
        ("magic-only", "truncated"),
        ("truncated", "truncated"),
        ("corrupted-chunk", "corrupt"),
    ],
)
def test_a_damaged_recording_is_refused_with_the_reason(
    tmp_path: Path, good: Path, kind: str, says: str
) -> None:
    path = _damaged(tmp_path, good, kind)
    with pytest.raises(BadRecordingError, match=says) as caught:
        check_recording(path)
    assert str(path) in str(caught.value)


def test_a_recording_without_messages_is_refused(tmp_path: Path) -> None:
    from bridge.recording import open_writer

    path = tmp_path / "nothing.mcap"
    with open_writer(path):
        pass
    with pytest.raises(BadRecordingError, match="no messages"):
        check_recording(path)


def test_the_probe_s_corrupted_chunk_of_the_shipped_recording_is_refused(tmp_path: Path) -> None:
    """F2: ``d[n-5000:n-40] = b'\\xaa'*4960`` on the shipped recording was a ZstdError traceback."""
    data = bytearray(SHIPPED.read_bytes())
    n = len(data)
    data[n - 5000 : n - 40] = b"\xaa" * 4960
    path = tmp_path / "corrupt.mcap"
    path.write_bytes(bytes(data))
    with pytest.raises(BadRecordingError):
        check_recording(path)


def test_a_shipped_recording_cut_in_half_is_reported_truncated(tmp_path: Path) -> None:
    data = SHIPPED.read_bytes()
    path = tmp_path / "half.mcap"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(BadRecordingError, match="truncated"):
        check_recording(path)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["empty", "magic-only", "truncated", "corrupted-chunk"])
def test_replay_of_a_damaged_file_exits_non_zero_in_one_line(tmp_path: Path, good: Path, kind: str) -> None:
    """F1: ``apprentice replay FILE --json`` exited 0 with "matched": 1 for an empty file."""
    path = _damaged(tmp_path, good, kind)
    command = [sys.executable, "-m", "bridge.cli", "replay", str(path), "--speed", "max", "--json"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stdout
    assert done.stdout == ""
    assert "Traceback" not in done.stderr
    assert done.stderr.startswith("error: ") and str(path) in done.stderr


def _bad_dim_memory(path: Path) -> None:
    import sqlite3

    import numpy as np

    from gwr.memory import PerceptualMemory

    with PerceptualMemory(path, backbone="b", dim=4) as memory:
        memory.learn("mug", np.random.default_rng(0).normal(size=(10, 4)))
    with sqlite3.connect(path) as db:
        db.execute("UPDATE meta SET value = 'four' WHERE key = 'dim'")
    db.close()


@pytest.mark.slow
@pytest.mark.parametrize("content", ["garbage", "empty", "bad-dim"])
@pytest.mark.parametrize(
    "verb",
    [
        ["knowledge", "list"],
        ["serve", "--nodes", "memory", "--listen", "tcp/127.0.0.1:0"],
        ["chat", "--nlu", "builtin", "--features", "handmade"],
    ],
    ids=["knowledge-list", "serve", "chat"],
)
def test_a_bad_memory_file_is_one_line_and_left_as_it_was(
    tmp_path: Path, verb: list[str], content: str
) -> None:
    """F3/F4: ``serve --memory`` and ``chat --memory`` ended in a traceback on a corrupt memory, a bad
    ``meta.dim`` even in ``knowledge list``; an empty file was taken and initialised."""
    path = tmp_path / "memory.sqlite"
    if content == "garbage":
        path.write_bytes(b"\x13" * 8192)
    elif content == "empty":
        path.touch()
    else:
        _bad_dim_memory(path)
    before = path.read_bytes()
    command = [sys.executable, "-m", "bridge.cli", *verb, "--memory", str(path)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL)
    assert done.returncode != 0
    assert "Traceback" not in done.stderr, done.stderr
    assert str(path) in done.stderr.strip().splitlines()[-1]
    assert path.read_bytes() == before


def test_the_shipped_recording_passes_the_check() -> None:
    assert check_recording(SHIPPED) > 600
