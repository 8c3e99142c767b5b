"""``apprentice chat`` driven through a pseudo-terminal, as a person types into it.

What is checked is what the person sees: start-up progress per component, the ``you>`` prompt
redrawn under every robot line (also one that arrives on its own), never ``you> robot>``, the ``:``
commands, no stray progress bar, "bye" ending the chat after the goodbye, Ctrl-D and Ctrl-C leaving
with a farewell.
"""

from __future__ import annotations

import ctypes
import os
import re
import signal
import sys
from pathlib import Path
from typing import Any

import pytest

pexpect = pytest.importorskip("pexpect")

pytestmark = pytest.mark.slow
STARTUP_S = 400.0  # all nodes on 2 busy cores: 50-80 s measured, Rasa not used
LEAVE_S = 30.0
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def _as_from_a_terminal() -> None:
    """Ctrl-C's SIGINT at its default, as a shell at a terminal starts the chat: a test run started in
    the background (``make test &``) passes SIGINT ignored to its children, and Python keeps it so."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _spawn(tmp_path: Path, *options: str) -> Any:
    env = {**os.environ, "APPRENTICE_STATE_DIR": str(tmp_path / "state"), "TERM": "xterm"}
    env.pop("CI", None)
    child = pexpect.spawn(
        sys.executable,
        ["-m", "bridge.cli", "chat", "--nlu", "builtin", *options],
        env=env,
        encoding="utf-8",
        timeout=60,
        dimensions=(50, 220),
        cwd=str(Path(__file__).resolve().parents[2]),
        preexec_fn=_as_from_a_terminal,
    )
    child.logfile_read = (tmp_path / "screen.txt").open("w")
    return child


def _screen(tmp_path: Path) -> str:
    return ANSI.sub("", (tmp_path / "screen.txt").read_text())


def test_a_typed_chat_as_a_person_sees_it(tmp_path: Path) -> None:
    child = _spawn(tmp_path, "--scene", "synthetic:banana", "--answer-timeout", "3")
    child.expect(r"ready after [\d.]+ s", timeout=STARTUP_S)
    child.expect_exact("you> ")
    child.sendline(":help")
    child.expect_exact(":show SPEC")
    child.expect_exact("you> ")
    child.sendline(":scenes")
    child.expect_exact("synthetic:mug")
    child.expect_exact("you> ")
    child.sendline(":show synthetic:no_such_thing")
    child.expect_exact("cannot show synthetic:no_such_thing: ")
    child.expect_exact("you> ")
    child.sendline(":show synthetic:mug")
    child.expect_exact("the camera now sees synthetic:mug")
    child.expect_exact("you> ")
    child.sendline("What is this?")
    child.expect(r"robot> [^\r\n]+\r\n")  # the answer
    # Unanswered (3 s), the robot speaks on its own; each of its lines is followed by the prompt.
    # The prompt is cleared (\r, erase line), the line written, the prompt drawn again.
    child.expect(r"you> \r\x1b\[Krobot> [^\r\n]+\r\nyou> ", timeout=120)
    child.sendline("bye")
    child.expect_exact("robot> Goodbye!")
    child.expect(pexpect.EOF, timeout=LEAVE_S)
    child.close()
    screen = _screen(tmp_path)
    for component in ("libraries", "camera", "vision", "memory", "nlu", "dialogue", "words"):
        assert re.search(rf"  {component}\s+(ready|loaded) in\s+[\d.]+ s", screen), component
    assert "you> robot>" not in screen
    assert "Loading weights" not in screen and "it/s]" not in screen
    assert "Traceback" not in screen
    assert child.exitstatus == 0


@pytest.mark.parametrize("key", ["d", "c"])
def test_ctrl_d_and_ctrl_c_leave_at_once_with_a_farewell(tmp_path: Path, key: str) -> None:
    child = _spawn(tmp_path, "--nodes", "camera,memory")
    child.expect(r"ready after [\d.]+ s", timeout=STARTUP_S)
    child.expect_exact("you> ")
    if key == "c":
        child.send("hel")  # Ctrl-C in the middle of a line (Ctrl-D there would delete, not quit)
    child.sendcontrol(key)
    # At once, not after the robot's 120 s answer time-out: about a second on 2 busy cores (the
    # figures are in bridge/commands/chat.py _close); the deadlines are a loaded CI's.
    child.expect_exact("robot> Goodbye!", timeout=LEAVE_S)
    child.expect(pexpect.EOF, timeout=LEAVE_S)
    child.close()
    assert "Traceback" not in _screen(tmp_path)


def _other_thread_taking(pid: int, signum: int) -> int:
    """A thread of process ``pid``, not its main one, that does not block ``signum`` (Linux /proc)."""
    for task in sorted(Path(f"/proc/{pid}/task").iterdir(), key=lambda t: int(t.name)):
        blocked = re.search(r"^SigBlk:\s*([0-9a-f]+)$", (task / "status").read_text(), re.MULTILINE)
        if int(task.name) != pid and blocked and not int(blocked.group(1), 16) >> (signum - 1) & 1:
            return int(task.name)
    pytest.skip(f"every thread of the chat but the main one blocks signal {signum}")


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux's /proc to pick a thread")
def test_ctrl_c_taken_by_another_thread_still_leaves(tmp_path: Path) -> None:
    """The kernel may give the terminal's SIGINT to any thread of the chat (Zenoh's, the reader's):
    the main thread must still wake to run Python's handler (an untimed wait never did)."""
    tgkill = getattr(ctypes.CDLL(None, use_errno=True), "tgkill", None)
    if tgkill is None:
        pytest.skip("this C library has no tgkill")
    child = _spawn(tmp_path, "--nodes", "camera,memory")
    child.expect(r"ready after [\d.]+ s", timeout=STARTUP_S)
    child.expect_exact("you> ")
    assert tgkill(child.pid, _other_thread_taking(child.pid, signal.SIGINT), signal.SIGINT) == 0
    child.expect_exact("robot> Goodbye!", timeout=LEAVE_S)
    child.expect(pexpect.EOF, timeout=LEAVE_S)
    child.close()
    assert "Traceback" not in _screen(tmp_path)
