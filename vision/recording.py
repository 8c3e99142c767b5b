"""Teaching-session recordings in MCAP: frames and JSON messages, timestamped, streamed.

One MCAP channel per stream, named by the caller (:class:`Channels`): the bridge names them after its
bus keys (``bridge.recording.CHANNELS``: ``camera/rgbd``, ``speech/in``, ...), so a recording opens in
standard MCAP tools (``mcap info``, Foxglove) and replays headless. This module knows encodings, not keys:

the frame channel              message encoding ``apprentice-rgbd``: the binary frame encoding of
                               :mod:`vision.frame` (no schema; the encoding is documented there)
every other channel            message encoding ``json`` with a JSON-Schema ``object`` schema

The payload bytes are stored exactly as given, so a replay publishes the very bytes that were recorded
(bit-exact round trip). Writing goes through MCAP's chunked writer and reading through its non-seeking
reader, one chunk in memory at a time: a 10-minute session at 15 Hz never has to fit in memory.

Bad input: writing on a channel the writer was not opened with, or a payload that is not a valid frame /
JSON object, raises :class:`RecordingError`. A reader opened with :class:`Channels` skips any other
channel with a warning (``strict=True`` raises instead); one opened without reads every channel by its
message encoding. A frame that does not decode is skipped with a warning; a truncated file yields
everything before the damage, then warns (or raises when strict).
"""

from __future__ import annotations

import json
import logging
import math
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from mcap.writer import CompressionType, Writer

from vision.frame import DepthEncoding, FrameDecodeError, RGBDFrame, decode_frame, encode_frame

log = logging.getLogger(__name__)

FRAME_ENCODING = "apprentice-rgbd"
JSON_ENCODING = "json"
PROFILE = "apprentice"
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class RecordingError(ValueError):
    """A recording cannot be written or read as asked; the message names the file and the problem."""


@dataclass(frozen=True)
class Channels:
    """The channels of a recording: ``frames`` holds RGB-D frames, each of ``json`` JSON objects."""

    frames: str
    json: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.frames in self.json or len(set(self.json)) != len(self.json):
            raise RecordingError(f"channel names must be distinct: {self.frames!r}, {self.json}")

    @property
    def names(self) -> tuple[str, ...]:
        return (self.frames, *self.json)

    def with_json(self, names: Iterable[str]) -> Channels:
        """These channels plus the JSON channels ``names`` (those already here are kept once)."""
        return Channels(self.frames, (*self.json, *(n for n in names if n not in self.names)))


@dataclass(frozen=True)
class Record:
    """One recorded message: its relative key, time (s) and the payload bytes exactly as recorded."""

    key: str
    stamp: float
    payload: bytes

    encoding: str = JSON_ENCODING

    @property
    def is_frame(self) -> bool:
        return self.encoding == FRAME_ENCODING

    def frame(self) -> RGBDFrame:
        """The payload of a frame record as a frame (FrameDecodeError if it is not one)."""
        return decode_frame(self.payload)

    def json(self) -> dict[str, Any]:
        """The payload of a JSON channel as an object."""
        obj = json.loads(self.payload)
        if not isinstance(obj, dict):
            raise ValueError(f"{self.key}: payload is not a JSON object")
        return obj


def _nanos(stamp: float) -> int:
    if not math.isfinite(stamp) or stamp < 0:
        raise RecordingError(f"timestamp must be a finite, non-negative number of seconds, got {stamp!r}")
    return round(stamp * 1e9)


class SessionWriter:
    """Streams a session into an MCAP file; use as a context manager (the file is finished on exit)."""

    def __init__(
        self,
        path: str | Path,
        *,
        channels: Channels,
        depth_encoding: DepthEncoding = "16UC1",
        compression: str = "zstd",
        chunk_size: int = 4 * 1024 * 1024,
    ) -> None:
        if compression not in _COMPRESSION:
            raise RecordingError(
                f"{path}: unknown compression {compression!r} (use {', '.join(_COMPRESSION)})"
            )
        self.path = Path(path)
        self.depth_encoding: DepthEncoding = depth_encoding
        try:
            self._stream: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as exc:
            raise RecordingError(f"{self.path}: cannot write ({exc.strerror or exc})") from None
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=_COMPRESSION[compression])
        self._writer.start(profile=PROFILE, library="apprentice vision.recording")
        self._channels: dict[str, int] = {}
        self._sequence = 0
        self._closed = False
        self.channels = channels
        self._channels[channels.frames] = self._writer.register_channel(
            channels.frames, FRAME_ENCODING, 0, {"encoding": "vision/frame.py APRGBD01"}
        )
        schema = self._writer.register_schema("object", "jsonschema", json.dumps({"type": "object"}).encode())
        for key in channels.json:
            self._channels[key] = self._writer.register_channel(key, JSON_ENCODING, schema)

    def write_frame(self, frame: RGBDFrame, stamp: float | None = None) -> None:
        """Record a frame (at its own stamp unless ``stamp`` is given)."""
        data = encode_frame(frame, self.depth_encoding)
        self._add(self.channels.frames, data, frame.stamp if stamp is None else stamp)

    def write_json(self, key: str, obj: dict[str, Any], stamp: float) -> None:
        """Record a JSON object on the channel ``key``."""
        if not isinstance(obj, dict):
            raise RecordingError(f"{self.path}: {key}: expected a JSON object, got {type(obj).__name__}")
        try:
            data = json.dumps(obj, allow_nan=False, separators=(",", ":")).encode()
        except (TypeError, ValueError) as exc:
            raise RecordingError(f"{self.path}: {key}: not JSON-serialisable ({exc})") from None
        self.write(key, data, stamp)

    def write(self, key: str, payload: bytes | bytearray | memoryview, stamp: float) -> None:
        """Record payload bytes exactly as received on ``key`` (what a bridge recorder does)."""
        data = bytes(payload)
        if key == self.channels.frames:
            try:
                decode_frame(data)
            except FrameDecodeError as exc:
                raise RecordingError(f"{self.path}: {key}: {exc}") from None
        elif key in self._channels:
            try:
                obj = json.loads(data)
            except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise RecordingError(f"{self.path}: {key}: payload is not JSON ({exc})") from None
            if not isinstance(obj, dict):
                raise RecordingError(f"{self.path}: {key}: payload must be a JSON object")
        self._add(key, data, stamp)

    def _add(self, key: str, data: bytes, stamp: float) -> None:
        if self._closed:
            raise RecordingError(f"{self.path}: the recording is already closed")
        if key not in self._channels:
            known = ", ".join(self._channels)
            raise RecordingError(f"{self.path}: unknown channel {key!r} (known: {known}; see Channels)")
        t = _nanos(stamp)
        self._writer.add_message(
            self._channels[key], log_time=t, data=data, publish_time=t, sequence=self._sequence
        )
        self._sequence += 1

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self._writer.finish()
            self._stream.close()

    def __enter__(self) -> SessionWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


class SessionReader:
    """Streams the records of an MCAP session in file order; iterate it, or call :meth:`frames`."""

    def __init__(self, path: str | Path, strict: bool = False, channels: Channels | None = None) -> None:
        self.path = Path(path)
        self.strict = strict
        self.channels = channels  # None: every channel, read by its message encoding
        self.skipped = 0
        if not self.path.is_file():
            raise RecordingError(f"{self.path}: no such recording")

    def __iter__(self) -> Iterator[Record]:
        return self.records()

    def records(self, keys: Iterable[str] | None = None) -> Iterator[Record]:
        """Every (wanted) record, skipping what is unknown or corrupt with a warning unless strict."""
        wanted = set(keys) if keys is not None else None
        count = 0
        warned: set[str] = set()
        with open(self.path, "rb") as stream:
            try:
                reader = NonSeekingReader(stream, validate_crcs=True)
                for _schema, channel, message in reader.iter_messages(log_time_order=False):
                    record = self._check(channel.topic, channel.message_encoding, message, warned)
                    if record is not None and (wanted is None or record.key in wanted):
                        count += 1
                        yield record
            except RecordingError:
                raise
            except (McapError, struct.error, EOFError, ValueError, OSError) as exc:
                self._damaged(count, exc)

    def frames(self) -> Iterator[RGBDFrame]:
        """The recorded frames, decoded (a frame that does not decode is skipped with a warning)."""
        wanted = None if self.channels is None else {self.channels.frames}
        for record in self.records(wanted):
            if not record.is_frame:
                continue
            try:
                yield record.frame()
            except FrameDecodeError as exc:
                self._problem(f"frame at {record.stamp:.3f} s: {exc}")

    def _check(self, topic: str, encoding: str, message: Any, warned: set[str]) -> Record | None:
        if self.channels is not None and topic not in self.channels.names:
            if topic not in warned:
                warned.add(topic)
                self._problem(f"unknown channel {topic!r}; its messages are skipped")
            self.skipped += 1
            return None
        if self.channels is None:
            expected = (
                encoding if encoding in (FRAME_ENCODING, JSON_ENCODING) else f"{FRAME_ENCODING} or json"
            )
        else:
            expected = FRAME_ENCODING if topic == self.channels.frames else JSON_ENCODING
        if encoding != expected:
            self._problem(f"channel {topic!r} has message encoding {encoding!r}, expected {expected!r}")
            self.skipped += 1
            return None
        return Record(topic, message.log_time / 1e9, bytes(message.data), encoding)

    def _problem(self, what: str) -> None:
        if self.strict:
            raise RecordingError(f"{self.path}: {what}")
        log.warning("%s: %s", self.path, what)

    def _damaged(self, count: int, exc: Exception) -> None:
        what = f"file is truncated or corrupt after {count} messages ({type(exc).__name__}: {exc})"
        if self.strict:
            raise RecordingError(f"{self.path}: {what}") from None
        log.warning("%s: %s", self.path, what)


def summarize(path: str | Path) -> dict[str, Any]:
    """Message counts per channel and the time span of a recording (streams the whole file)."""
    counts: dict[str, int] = {}
    first = last = None
    for record in SessionReader(path):
        counts[record.key] = counts.get(record.key, 0) + 1
        first = record.stamp if first is None else min(first, record.stamp)
        last = record.stamp if last is None else max(last, record.stamp)
    return {"path": str(path), "messages": counts, "start": first, "end": last}
