"""Headless replay of a recorded session through the real nodes over Zenoh.

The recording's frames and user utterances are published again — at their recorded times
(``speed=1``) or as fast as the pipeline takes them (``speed=None``: each frame waits until vision
has processed the previous one) — to the vision, NLU, memory and dialogue nodes; the robot's
answers are compared, turn by turn, with the recorded ones. Before publishing what was recorded
after the robot's k-th line, the replay waits until the replayed robot has said k lines, so the
conversation stays in step whatever the speed. Given the same memory file, replay is deterministic.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from bridge import protocol
from vision.recording import FRAME_KEY, Record, SessionReader

log = logging.getLogger(__name__)
ANSWER_TIMEOUT_S = 60.0
FRAME_TIMEOUT_S = 5.0


@dataclass
class Turn:
    user: str | None  # None: what the robot said before the user's first utterance
    expected: list[str] = field(default_factory=list)
    actual: list[str] = field(default_factory=list)

    @property
    def matched(self) -> bool:
        return self.expected == self.actual

    def to_json(self) -> dict[str, Any]:
        return {"user": self.user, "expected": self.expected, "actual": self.actual, "matched": self.matched}


@dataclass
class ReplayResult:
    turns: list[Turn]
    knowledge: list[str]
    frames: int

    def to_json(self) -> dict[str, Any]:
        return {
            "turns": [t.to_json() for t in self.turns],
            "matched": sum(t.matched for t in self.turns),
            "mismatched": sum(not t.matched for t in self.turns),
            "knowledge": self.knowledge,
            "frames": self.frames,
        }


class _Listener:
    """The replayed robot's lines and vision's processed-frame stamps, as they arrive."""

    def __init__(self, session: zenoh.Session, robot: str) -> None:
        self.said: list[str] = []
        self.processed = 0.0
        self._changed = threading.Condition()
        self._subscribers = [
            session.declare_subscriber(protocol.key(robot, protocol.SPEECH_OUT), self._on_speech),
            session.declare_subscriber(protocol.key(robot, protocol.VISION_OBJECTS), self._on_objects),
        ]

    def _on_speech(self, sample: zenoh.Sample) -> None:
        with self._changed:
            self.said.append(json.loads(sample.payload.to_bytes())["text"])
            self._changed.notify_all()

    def _on_objects(self, sample: zenoh.Sample) -> None:
        with self._changed:
            self.processed = float(json.loads(sample.payload.to_bytes()).get("stamp", 0.0))
            self._changed.notify_all()

    def wait_lines(self, count: int, timeout: float) -> bool:
        with self._changed:
            return self._changed.wait_for(lambda: len(self.said) >= count, timeout)

    def wait_processed(self, stamp: float, timeout: float) -> bool:
        with self._changed:
            return self._changed.wait_for(lambda: self.processed >= stamp, timeout)

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()


def replay(path: Path, client: zenoh.Session, robot: str, speed: float | None) -> ReplayResult:
    """Publish the recording at ``path`` to the robot's running nodes and compare the answers."""
    listener = _Listener(client, robot)
    frames_out = client.declare_publisher(protocol.key(robot, protocol.CAMERA_RGBD))
    speech_out = client.declare_publisher(protocol.key(robot, protocol.SPEECH_IN))
    turns = [Turn(user=None)]
    recorded_lines = frames = 0
    try:
        for record, delay in _paced(SessionReader(path).records(), speed):
            if delay > 0:
                time.sleep(delay)
            if record.key == protocol.SPEECH_OUT:
                recorded_lines += 1
                turns[-1].expected.append(json.loads(record.payload)["text"])
                continue
            if not listener.wait_lines(recorded_lines, ANSWER_TIMEOUT_S):
                log.warning("the robot said %d of %d recorded lines", len(listener.said), recorded_lines)
            if record.key == FRAME_KEY:
                frames += 1
                frames_out.put(record.payload)
                if speed is None:  # as fast as the pipeline takes them: wait for this frame
                    listener.wait_processed(record.frame().stamp, FRAME_TIMEOUT_S)
            elif record.key == protocol.SPEECH_IN:
                speech_out.put(record.payload)
                turns.append(Turn(user=json.loads(record.payload)["text"]))
        listener.wait_lines(recorded_lines, ANSWER_TIMEOUT_S)
        time.sleep(0.5)  # anything the robot says beyond the recording still counts as a mismatch
        _assign(turns, listener.said)
    finally:
        listener.close()
        frames_out.undeclare()
        speech_out.undeclare()
    return ReplayResult(turns, [], frames)


def _paced(records: Iterator[Record], speed: float | None) -> Iterator[tuple[Record, float]]:
    """Each record with how long to wait before it: the recorded gap divided by ``speed``, or 0."""
    start_record: float | None = None
    start_wall = time.monotonic()
    for record in records:
        if record.key not in (FRAME_KEY, protocol.SPEECH_IN, protocol.SPEECH_OUT):
            continue
        if speed is None:
            yield record, 0.0
            continue
        if start_record is None:
            start_record = record.stamp
        due = start_wall + (record.stamp - start_record) / speed
        yield record, due - time.monotonic()


def _assign(turns: list[Turn], said: list[str]) -> None:
    """Split the replayed lines over the turns as the recorded ones were (extra lines go to the last)."""
    position = 0
    for turn in turns:
        turn.actual = said[position : position + len(turn.expected)]
        position += len(turn.expected)
    turns[-1].actual.extend(said[position:])
