"""Recording a live session: every message on the recorded keys goes, as received, into an MCAP file.

The file format is vision.recording's (one channel per key expression, payload bytes exactly as
published), so ``apprentice replay`` can publish the very same bytes again.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Any

import zenoh

from bridge import protocol
from vision.recording import FRAME_KEY, JSON_KEYS, RecordingError, SessionWriter

log = logging.getLogger(__name__)
RECORDED_KEYS = (FRAME_KEY, *JSON_KEYS)


class SessionRecorder:
    """Subscribes to the recorded keys of ``robot`` and streams them into ``path`` until closed."""

    def __init__(self, session: zenoh.Session, robot: str, path: Path, *, frames: bool = True) -> None:
        self.writer = SessionWriter(path)
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        keys = RECORDED_KEYS if frames else JSON_KEYS
        self._subscribers: list[Any] = [
            session.declare_subscriber(protocol.key(robot, relative), self._writer_for(relative))
            for relative in keys
        ]

    def _writer_for(self, relative: str) -> Any:
        def write(sample: zenoh.Sample) -> None:
            try:
                with self._lock:
                    self.writer.write(relative, sample.payload.to_bytes(), time.time())
                    self.counts[relative] = self.counts.get(relative, 0) + 1
            except RecordingError as exc:  # a malformed message is not recorded, and not fatal
                log.warning("not recorded: %s", exc)

        return write

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()
        with self._lock:
            self.writer.close()
        log.info("recorded %s into %s", self.counts, self.writer.path)
