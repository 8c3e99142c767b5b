"""Recording a live session: every message on the recorded keys goes, as received, into an MCAP file.

The file format is vision.recording's (one channel per key expression, payload bytes exactly as
published), so ``apprentice replay`` can publish the very same bytes again. The keys are the bus's
(bridge.protocol); each JSON payload is checked by its message class before it is written, so a
recording never holds a message the nodes would refuse.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from bridge import protocol
from vision.recording import Channels, RecordingError, SessionReader, SessionWriter

log = logging.getLogger(__name__)
RECORDED_JSON_KEYS = protocol.RECORDED_JSON_KEYS
RECORDED_KEYS = (protocol.CAMERA_RGBD, *RECORDED_JSON_KEYS)
CHANNELS = Channels(protocol.CAMERA_RGBD, RECORDED_JSON_KEYS)  # the MCAP channels: the relative keys


def open_writer(path: str | Path, **options: Any) -> SessionWriter:
    """A recording with the bus's channels (``options``: vision.recording.SessionWriter's)."""
    return SessionWriter(path, channels=CHANNELS, **options)


def open_reader(path: str | Path, strict: bool = False) -> SessionReader:
    """A reader of the bus's channels: any other channel is skipped with a warning (strict: refused)."""
    return SessionReader(path, strict=strict, channels=CHANNELS)


class SessionRecorder:
    """Subscribes to the recorded keys of ``robot`` and streams them into ``path`` until closed."""

    def __init__(self, session: zenoh.Session, robot: str, path: Path, *, frames: bool = True) -> None:
        self.writer = open_writer(path)
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        keys = RECORDED_KEYS if frames else RECORDED_JSON_KEYS
        self._subscribers: list[Any] = [
            session.declare_subscriber(protocol.key(robot, relative), self._writer_for(relative))
            for relative in keys
        ]

    def _writer_for(self, relative: str) -> Any:
        message = protocol.MESSAGES[relative][0] if relative in protocol.MESSAGES else None

        def write(sample: zenoh.Sample) -> None:
            payload = sample.payload.to_bytes()
            try:
                if message is not None:  # a frame is checked by the writer, which decodes it anyway
                    message.parse(payload)
                with self._lock:
                    self.writer.write(relative, payload, time.time())
                    self.counts[relative] = self.counts.get(relative, 0) + 1
            except (RecordingError, protocol.ProtocolError) as exc:  # not recorded, and not fatal
                log.warning("not recorded: %s", exc)

        return write

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()
        with self._lock:
            self.writer.close()
        log.info("recorded %s into %s", self.counts, self.writer.path)
