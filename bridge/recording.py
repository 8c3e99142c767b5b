"""Recording a live session: every message on the recorded keys goes, as received, into an MCAP file.

The file format is vision.recording's (one channel per key expression, payload bytes exactly as
published), so ``apprentice replay`` can publish the very same bytes again. The keys are the bus's
(bridge.protocol); each JSON payload is checked by its message class before it is written, so a
recording never holds a message the nodes would refuse.
"""

from __future__ import annotations

import functools
import logging
import queue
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
    """Subscribes to the recorded keys of ``robot`` and streams them into ``path`` until closed.

    One subscriber per recorded key, so that with ``frames=False`` the camera's frames are never
    sent to this session at all (``apprentice record --no-frames`` on another machine). Each
    callback runs on the Zenoh thread that delivers the sample (``indirect=False``, zenoh-python's
    unstable option, pinned with eclipse-zenoh), so the messages are noted in the order Zenoh
    delivered them, across keys, as one wildcard subscriber would: zenoh-python's default gives each
    subscriber a Python thread of its own, and "Yes." could then land before the line it answered.
    The callback only notes each message; one writer thread checks and writes them, so a slow write
    (a frame's chunk) never holds up Zenoh's threads. A program that answers the robot at machine
    speed (the demo's teacher) first waits until the recorder has noted the robot's lines
    (:meth:`wait_noted`), as a person hears them before answering.
    """

    def __init__(self, session: zenoh.Session, robot: str, path: Path, *, frames: bool = True) -> None:
        self.writer = open_writer(path)
        self.counts: dict[str, int] = {}  # written
        self._noted: dict[str, int] = {}  # arrived
        self._noted_changed = threading.Condition()
        self._arrived: queue.SimpleQueue[tuple[str, bytes, float] | None] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._write_arrived, name="recorder", daemon=True)
        self._thread.start()
        self._subscribers = [
            session.declare_subscriber(
                protocol.key(robot, relative),
                zenoh.handlers.Callback(functools.partial(self._note, relative), indirect=False),
            )
            for relative in (RECORDED_KEYS if frames else RECORDED_JSON_KEYS)
        ]

    def _note(self, relative: str, sample: zenoh.Sample) -> None:
        with self._noted_changed:
            self._arrived.put((relative, sample.payload.to_bytes(), time.time()))
            self._noted[relative] = self._noted.get(relative, 0) + 1
            self._noted_changed.notify_all()

    def wait_noted(self, relative: str, count: int, timeout: float) -> bool:
        """Whether ``count`` messages on ``relative`` have arrived (queued for the file) in ``timeout`` s."""
        with self._noted_changed:
            return self._noted_changed.wait_for(lambda: self._noted.get(relative, 0) >= count, timeout)

    def _write_arrived(self) -> None:
        while (item := self._arrived.get()) is not None:
            relative, payload, stamp = item
            message = protocol.MESSAGES[relative][0] if relative in protocol.MESSAGES else None
            try:
                if message is not None:  # a frame is checked by the writer, which decodes it anyway
                    message.parse(payload)
                self.writer.write(relative, payload, stamp)
                self.counts[relative] = self.counts.get(relative, 0) + 1
            except (RecordingError, protocol.ProtocolError) as exc:  # not recorded, and not fatal
                log.warning("not recorded: %s", exc)

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()
        self._arrived.put(None)  # after everything that arrived before the undeclare
        self._thread.join()
        self.writer.close()
        log.info("recorded %s into %s", self.counts, self.writer.path)
