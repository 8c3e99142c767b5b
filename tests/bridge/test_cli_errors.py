"""Every verb given bad arguments or bad files: one line on stderr, a non-zero exit, no traceback.

Each case runs ``apprentice`` as a user would, in a subprocess, so what is checked is exactly what
the terminal shows. Cases that would need the robot to start fail before it does (the scene, the
memory and the node names are checked first), so none takes long.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # ~20 subprocesses, each importing the CLI
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("bad")
    (folder / "corrupt.sqlite").write_bytes(b"this is not a database\n" * 10)
    (folder / "garbage.npz").write_bytes(b"garbage")
    (folder / "garbage.mcap").write_bytes(b"garbage")
    (folder / "bad.yml").write_text("turns: [\n")
    return folder


@pytest.fixture(scope="module")
def taken_port() -> Iterator[int]:
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        yield listener.getsockname()[1]


def apprentice(folder: Path, *argv: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "APPRENTICE_STATE_DIR": str(folder / "state")}
    return subprocess.run(
        [sys.executable, "-m", "bridge.cli", *argv],
        cwd=folder,
        env=env,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=300,
    )


CASES = {
    "usage": ["knowledge", "frob"],
    "bad number": ["chat", "--answer-timeout", "-1"],
    "unknown verb option": ["serve", "--no-such-option"],
    "corrupt memory (knowledge)": ["knowledge", "list", "--memory", "corrupt.sqlite"],
    "missing export": ["knowledge", "import", "missing.npz", "--memory", "m.sqlite"],
    "garbage export": ["knowledge", "import", "garbage.npz", "--memory", "m.sqlite"],
    "no memory": ["knowledge", "merge", "a", "b", "--memory", "none.sqlite"],
    "missing cloud": ["vision", "show", "missing.pcd"],
    "bad scene (serve)": ["serve", "--scene", "synthetic:no_such_thing"],
    "bad scene (chat)": ["chat", "--scene", "pcd:missing.pcd"],
    "bad scene scheme": ["serve", "--scene", "nope:x"],
    "unknown node": ["serve", "--nodes", "camera,bogus"],
    "option no node here reads": ["serve", "--nodes", "echo", "--scene", "synthetic:mug"],
    "corrupt memory (serve)": ["serve", "--nodes", "memory", "--memory", "corrupt.sqlite"],
    "corrupt memory (chat)": ["chat", "--memory", "corrupt.sqlite"],
    "corrupt memory (demo)": ["demo", "--memory", "corrupt.sqlite"],
    "garbage recording": ["replay", "garbage.mcap"],
    "bad dialogue script": ["test-dialogues", "bad.yml"],
    "bad dialogue script (check)": ["dialogue", "check", "bad.yml"],
    "unknown category": ["eval", "teacher", "--categories", "no_such_thing"],
    "a baseline with no real rows to time": ["bench", "vision", "--no-real", "--baseline-tree", "."],
}


@pytest.mark.parametrize("argv", CASES.values(), ids=CASES.keys())
def test_a_bad_argument_or_file_is_one_line_and_a_failure(files: Path, argv: list[str]) -> None:
    result = apprentice(files, *argv)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode != 0, result.stderr
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr + result.stdout


def test_a_port_in_use_is_one_line(files: Path, taken_port: int) -> None:
    result = apprentice(files, "serve", "--nodes", "echo", "--listen", f"tcp/127.0.0.1:{taken_port}")
    assert result.returncode != 0
    assert result.stderr.count("\n") == 1 and "Address already in use" in result.stderr, result.stderr


def test_vision_show_of_a_synthetic_showing_draws_it(files: Path) -> None:
    """It used to fail on every synthetic showing (a track with no points had an empty box)."""
    result = apprentice(files, "vision", "show", "synthetic:mug", "--out", "show.png")
    assert result.returncode == 0, result.stderr
    assert (files / "show.png").stat().st_size > 0
