"""Headless replay of a recorded session through the real nodes over Zenoh.

The recording's frames and user utterances are published again to the vision, NLU, memory and
dialogue nodes, and the robot's answers are compared, turn by turn, with the recorded ones.

Inputs go out in lockstep with the robot: each input (a frame or an utterance) waits until the
replayed robot has produced as many outputs — lines on ``speech/out``, changes on
``dialogue/state``, messages on ``vision/progress`` — as the recorded robot had when that input
arrived. A frame live vision never processed (no ``vision/objects`` report of it: dropped as stale)
is not replayed, and a frame that became the first view of a collection registered after it arrived
goes after that collection's start (vision announces it with ``"collected": 0`` and names every
view's frame). So collections take the same frames as they did live, and, given the same memory
file, the replay is deterministic.

Each frame waits until vision has processed it. ``speed=None`` ("max") sends each input as soon as
its cue holds; ``speed=1`` (or any factor) also keeps the recorded pace, the clock stopping while
the replay waits for the robot. A recording without vision's reports (written by hand) is
replayed frame by frame in file order.
"""

from __future__ import annotations

import contextlib
import logging
import struct
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh
import zstandard
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.records import Footer, Message, Statistics
from mcap.stream_reader import CRCValidationError, StreamReader

from bridge import protocol
from bridge.nodes.dialogue import DialogueNode
from bridge.recording import open_reader
from vision.frame import FrameDecodeError, decode_header
from vision.recording import Record, RecordingError

log = logging.getLogger(__name__)
ANSWER_TIMEOUT_S = 60.0
FRAME_TIMEOUT_S = 5.0
DIVERGED_TIMEOUT_S = 2.0  # once the replay has left the recorded path, do not wait a minute per step
OUTPUT_KEYS = (protocol.SPEECH_OUT, protocol.DIALOGUE_STATE, protocol.VISION_PROGRESS)
INPUT_KEYS = (protocol.CAMERA_RGBD, protocol.SPEECH_IN)
Counts = tuple[int, ...]  # outputs so far, one count per OUTPUT_KEYS


class BadRecordingError(RecordingError):
    """The file is not a whole, intact MCAP recording: empty, not MCAP, truncated or corrupt."""


def check_recording(path: Path) -> int:
    """The number of messages in an intact recording; BadRecordingError naming the damage otherwise.

    A replay must not pass on a file it could only partly read, so before any node starts the whole
    file is read once with MCAP's own checks: the magic at both ends, every record up to the footer
    (a file that stops before it is truncated), each chunk's and the data section's CRC, and the
    summary's message count against the messages actually read. (lz4 reports a bad chunk as a
    RuntimeError, zstandard as a ZstdError.)"""
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise BadRecordingError(f"{path}: no such recording ({exc.strerror or exc})") from None
    if size == 0:
        raise BadRecordingError(f"{path}: the file is empty, not a recording")
    try:
        messages, stated = _read_whole(path, size)
    except InvalidMagic:
        raise BadRecordingError(f"{path}: not an MCAP recording (bad magic bytes)") from None
    except (EndOfFile, EOFError, struct.error):
        raise BadRecordingError(f"{path}: the recording is truncated (it ends before its footer)") from None
    except CRCValidationError as exc:
        raise BadRecordingError(f"{path}: the recording is corrupt ({exc})") from None
    except (McapError, zstandard.ZstdError, RuntimeError, ValueError, UnicodeDecodeError) as exc:
        raise BadRecordingError(f"{path}: the recording is corrupt ({type(exc).__name__}: {exc})") from None
    if stated is not None and stated != messages:
        raise BadRecordingError(
            f"{path}: the recording is corrupt ({messages} messages, its summary says {stated})"
        )
    if messages == 0:
        raise BadRecordingError(f"{path}: the recording holds no messages: nothing to replay")
    return messages


def _read_whole(path: Path, size: int) -> tuple[int, int | None]:
    """Messages read, and the count the summary states (None without statistics); raises on damage."""
    messages, stated, footer = 0, None, False
    with open(path, "rb") as stream:
        reader = StreamReader(stream, validate_crcs=True, record_size_limit=size)
        for record in reader.records:
            if isinstance(record, Message):
                messages += 1
            elif isinstance(record, Statistics):
                stated = record.message_count
            elif isinstance(record, Footer):
                footer = True
    if not footer:
        raise EndOfFile()
    return messages, stated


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
    """The replayed robot's outputs (lines, state changes, progress) and vision's processed frames."""

    def __init__(self, session: zenoh.Session, robot: str) -> None:
        self.said: list[str] = []
        self.counts = [0] * len(OUTPUT_KEYS)
        self.processed = 0.0
        self._changed = threading.Condition()
        self._subscribers = [
            session.declare_subscriber(protocol.key(robot, relative), self._counter(i))
            for i, relative in enumerate(OUTPUT_KEYS)
        ]
        self._subscribers.append(
            session.declare_subscriber(protocol.key(robot, protocol.VISION_OBJECTS), self._on_objects)
        )

    def _counter(self, index: int) -> Any:
        def count(sample: zenoh.Sample) -> None:
            with self._changed:
                if OUTPUT_KEYS[index] == protocol.SPEECH_OUT:
                    self.said.append(protocol.SpeechOut.parse(sample.payload.to_bytes()).text)
                self.counts[index] += 1
                self._changed.notify_all()

        return count

    def _on_objects(self, sample: zenoh.Sample) -> None:
        with self._changed:
            self.processed = protocol.VisionObjects.parse(sample.payload.to_bytes()).stamp
            self._changed.notify_all()

    def wait_lines(self, count: int, timeout: float) -> bool:
        with self._changed:
            return self._changed.wait_for(lambda: len(self.said) >= count, timeout)

    def wait_counts(self, barrier: Counts, timeout: float) -> bool:
        with self._changed:
            return self._changed.wait_for(
                lambda: all(have >= want for have, want in zip(self.counts, barrier, strict=True)), timeout
            )

    def wait_processed(self, stamp: float, timeout: float) -> bool:
        with self._changed:
            return self._changed.wait_for(lambda: self.processed >= stamp, timeout)

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()


def replay(
    path: Path, client: zenoh.Session, robot: str, speed: float | None, dialogue: DialogueNode
) -> ReplayResult:
    """Publish the recording at ``path`` to the robot's running nodes and compare the answers;
    ``dialogue``: the replayed robot's dialogue node, whose idle signal ends the replay."""
    with _Replayer(client, robot, dialogue) as replayer:
        replayer.run(path, speed)
        return replayer.result()


@dataclass(frozen=True)
class Cue:
    """When an input goes out in a lockstep replay: after the recorded record ``after`` (its own
    position, or later for a frame a collection registered after its arrival took a view from), once
    the replayed robot has produced ``barrier`` outputs. ``barrier`` None: the input is not replayed."""

    after: int
    barrier: Counts | None


class _Replayer:
    """Publishes a recording's inputs and collects the turns; one replay."""

    def __init__(self, client: zenoh.Session, robot: str, dialogue: DialogueNode) -> None:
        self.dialogue = dialogue
        self.listener = _Listener(client, robot)
        self.said_before = dialogue.said  # lines the node said before the replay listened
        self.frames_out = client.declare_publisher(protocol.key(robot, protocol.CAMERA_RGBD))
        self.speech_out = client.declare_publisher(protocol.key(robot, protocol.SPEECH_IN))
        self.turns = [Turn(user=None)]
        self.recorded_lines = self.frames = 0
        self.timeout, self.diverged = ANSWER_TIMEOUT_S, False

    def run(self, path: Path, speed: float | None) -> None:
        """Each input once the robot has produced its cue's outputs; at the recorded pace divided by
        ``speed`` (the clock stops while the replay waits for the robot), or as fast as it goes."""
        cues = iter(lockstep_cues(path))
        self.clock = _Clock(speed)
        deferred: list[tuple[int, Record, Counts]] = []  # frames waiting for a later position
        for position, record in enumerate(open_reader(path).records()):
            while deferred and deferred[0][0] < position:
                self._cued(*deferred.pop(0)[1:])
            if record.key == protocol.SPEECH_OUT:
                self._expect(record)
            elif record.key in INPUT_KEYS:
                cue = next(cues)
                if cue.barrier is None:  # live vision never processed this frame
                    continue
                if cue.after > position:
                    deferred.append((cue.after, record, cue.barrier))
                    deferred.sort(key=lambda item: item[0])
                else:
                    self._cued(record, cue.barrier)
        for _after, record, barrier in deferred:
            self._cued(record, barrier)

    def _cued(self, record: Record, barrier: Counts) -> None:
        self.clock.sleep_until(record.stamp)
        timeout = 0.0 if self.diverged and record.key == protocol.CAMERA_RGBD else self.timeout
        with self.clock.stopped():
            self._in_step(self.listener.wait_counts(barrier, timeout), record)
        self._send(record)

    def _expect(self, record: Record) -> None:
        self.recorded_lines += 1
        self.turns[-1].expected.append(protocol.SpeechOut.parse(record.payload).text)

    def _in_step(self, in_step: bool, record: Record) -> None:
        if not in_step and not self.diverged:
            log.warning("the replay left the recorded path before %s at %.3f s", record.key, record.stamp)
            self.diverged, self.timeout = True, DIVERGED_TIMEOUT_S

    def _send(self, record: Record) -> None:
        if record.key == protocol.CAMERA_RGBD:
            self.frames += 1
            self.frames_out.put(record.payload)
            with self.clock.stopped():  # every frame is processed, as it was live
                self.listener.wait_processed(_stamp(record), FRAME_TIMEOUT_S)
        else:
            self.speech_out.put(record.payload)
            self.turns.append(Turn(user=protocol.SpeechIn.parse(record.payload).text))

    def result(self) -> ReplayResult:
        self.listener.wait_lines(self.recorded_lines, self.timeout)
        # Anything the robot says beyond the recording still counts as a mismatch: once the dialogue
        # is idle it says nothing more, and each line it said is awaited here.
        self.dialogue.wait_idle(self.timeout)
        self.listener.wait_lines(self.dialogue.said - self.said_before, self.timeout)
        _assign(self.turns, self.listener.said)
        return ReplayResult(self.turns, [], self.frames)

    def __enter__(self) -> _Replayer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.listener.close()
        self.frames_out.undeclare()
        self.speech_out.undeclare()


def lockstep_cues(path: Path) -> list[Cue]:
    """The cue of each input record, in file order.

    An input waits for what the robot had produced when it arrived. A frame that live vision took a
    view from, for a collection registered after the frame arrived (vision processed it late), goes
    after that registration ("collected": 0) and waits for it."""
    counts = [0] * len(OUTPUT_KEYS)
    cues: list[Cue] = []
    frame_at: dict[float, int] = {}  # frame stamp -> its index in cues
    processed: set[float] = set()
    start: tuple[int, Counts] | None = None  # position and outputs at the current collection's start
    for position, record in enumerate(open_reader(path).records()):
        if record.key in OUTPUT_KEYS:
            counts[OUTPUT_KEYS.index(record.key)] += 1
        if record.key in INPUT_KEYS:
            if record.key == protocol.CAMERA_RGBD:
                frame_at[_stamp(record)] = len(cues)
            cues.append(Cue(position, tuple(counts)))
        elif record.key == protocol.VISION_OBJECTS:
            processed.add(protocol.VisionObjects.parse(record.payload).stamp)
        elif record.key == protocol.VISION_PROGRESS:
            message = protocol.CollectProgress.parse(record.payload)
            if message.collected == 0:
                start = (position, tuple(counts))
            index = frame_at.get(message.frame_stamp if message.frame_stamp is not None else -1.0)
            if start is not None and index is not None and cues[index].after < start[0]:
                cues[index] = Cue(*start)
    if processed:  # frames live vision never processed are not replayed
        for stamp, index in frame_at.items():
            if stamp not in processed:
                cues[index] = Cue(cues[index].after, None)
    return cues


def _stamp(record: Record) -> float:
    try:
        return float(decode_header(record.payload)["stamp"])
    except FrameDecodeError:
        return -1.0


class _Clock:
    """The recording's time on the wall clock, divided by ``speed`` (None: no waiting at all); time
    spent waiting for the robot is not counted, so one slow answer does not rush what follows."""

    def __init__(self, speed: float | None) -> None:
        self.speed = speed
        self._origin: tuple[float, float] | None = None  # (recorded stamp, wall time) of the start

    def sleep_until(self, stamp: float) -> None:
        if self.speed is None:
            return
        if self._origin is None:
            self._origin = (stamp, time.monotonic())
        delay = self._origin[1] + (stamp - self._origin[0]) / self.speed - time.monotonic()
        if delay > 0:
            time.sleep(delay)

    @contextlib.contextmanager
    def stopped(self) -> Iterator[None]:
        began = time.monotonic()
        try:
            yield
        finally:
            if self._origin is not None:
                self._origin = (self._origin[0], self._origin[1] + time.monotonic() - began)


def _assign(turns: list[Turn], said: list[str]) -> None:
    """Split the replayed lines over the turns as the recorded ones were (extra lines go to the last)."""
    position = 0
    for turn in turns:
        turn.actual = said[position : position + len(turn.expected)]
        position += len(turn.expected)
    turns[-1].actual.extend(said[position:])
