"""Headless replay: a recorded session published again through the real nodes, answers compared."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from vision.recording import SessionWriter
from vision.synthetic import render_showing

GREETING = "Hello! Show me an object and ask me what it is, or tell me its name."


def write_session(path: Path) -> None:
    """A short session: the robot greeted, asked what it knows, with a mug on the table meanwhile."""
    frames = render_showing("mug", 1, 1, n_frames=4)
    with SessionWriter(path) as writer:
        t = 100.0
        for frame in frames:
            frame.stamp = t
            writer.write_frame(frame, t)
            t += 0.1
        writer.write_json(
            "speech/in", {"text": "hello", "source": "typed", "confidence": None, "stamp": t}, t
        )
        writer.write_json("speech/out", {"text": GREETING, "stamp": t + 0.1}, t + 0.1)
        writer.write_json(
            "speech/in", {"text": "what do you know?", "source": "typed", "stamp": t + 1}, t + 1
        )
        writer.write_json("speech/out", {"text": "I know everything.", "stamp": t + 1.1}, t + 1.1)


def test_replay_compares_the_robot_with_the_recording(tmp_path: Path) -> None:
    recording = tmp_path / "session.mcap"
    write_session(recording)
    command = [
        sys.executable,
        "-m",
        "bridge.cli",
        "replay",
        str(recording),
        "--json",
        "--features",
        "handmade",
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["frames"] == 4
    turns = [t for t in result["turns"] if t["user"] is not None]
    assert [t["user"] for t in turns] == ["hello", "what do you know?"]
    assert turns[0]["actual"] == [GREETING] and turns[0]["matched"]
    assert turns[1]["actual"] == ["I don't know any objects yet."] and not turns[1]["matched"]
    assert (result["matched"], result["mismatched"]) == (2, 1)  # the opening (silent) turn matches too
    assert result["knowledge"] == []


def test_replay_of_a_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    command = [
        sys.executable,
        "-m",
        "bridge.cli",
        "replay",
        str(tmp_path / "nope.mcap"),
        "--features",
        "handmade",
    ]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2
    assert "no such recording" in done.stderr
