"""Headless replay: a recorded session published again through the real nodes, answers compared."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from bridge.recording import open_writer
from vision.synthetic import render_showing

pytestmark = pytest.mark.slow  # every test here starts processes

GREETING = "Hello! Show me an object and ask me what it is, or tell me its name."


def write_session(path: Path) -> None:
    """A short session: the robot greeted, asked what it knows, with a mug on the table meanwhile."""
    frames = render_showing("mug", 1, 1, n_frames=4)
    with open_writer(path) as writer:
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


SHIPPED = Path(__file__).resolve().parents[2] / "corpora" / "recordings" / "teach-three.mcap"


def test_the_shipped_teaching_session_replays_turn_for_turn() -> None:
    """corpora/recordings/teach-three.mcap: three objects taught (the third after a correction),
    then each asked about again; replayed headless, every answer is the recorded one."""
    command = [sys.executable, "-m", "bridge.cli", "replay", str(SHIPPED), "--json"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    said = [t["user"] for t in result["turns"] if t["user"] is not None]
    assert said.count("What is this?") == 4 and "No, it's a cup." in said
    assert result["frames"] > 150
    assert result["mismatched"] == 0, [t for t in result["turns"] if not t["matched"]]
    assert result["knowledge"] == ["mug", "banana", "cup"]


def test_lockstep_cues_follow_what_vision_did_live(tmp_path: Path) -> None:
    """A frame vision processed after a collection began goes after its start; a frame vision
    dropped live is not replayed; everything else waits for the outputs before it."""
    from bridge.replay import Cue, lockstep_cues

    first, late, dropped = render_showing("mug", 1, 1, n_frames=3)
    path = tmp_path / "cues.mcap"
    with open_writer(path) as writer:
        for stamp, frame in ((1.0, first), (2.0, late), (3.0, dropped)):
            frame.stamp = stamp
        writer.write_frame(first, 1.0)  # position 0
        writer.write_json("vision/objects", {"stamp": 1.0}, 1.01)
        writer.write_frame(late, 2.0)  # position 2: arrives before "Yes." ...
        writer.write_json("speech/in", {"text": "Yes.", "source": "typed"}, 2.01)
        writer.write_json("speech/out", {"text": "Ok, could you show me the mug?"}, 2.02)
        progress = {"request_id": 1, "collected": 0, "needed": 30, "frame_stamp": None}
        writer.write_json("vision/progress", progress, 2.03)  # position 5
        writer.write_json("vision/objects", {"stamp": 2.0}, 2.04)  # ... and was processed after it
        writer.write_json("vision/progress", {**progress, "collected": 1, "frame_stamp": 2.0}, 2.05)
        writer.write_frame(dropped, 3.0)  # never processed
    assert lockstep_cues(path) == [
        Cue(0, (0, 0, 0)),
        Cue(5, (1, 0, 1)),  # after the collection's start, waiting for it
        Cue(3, (0, 0, 0)),
        Cue(8, None),
    ]
