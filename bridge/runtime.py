"""Run a set of nodes on one Zenoh session until asked to stop (a signal, or an Event)."""

from __future__ import annotations

import logging
import signal
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import zenoh

from bridge.config import ZenohSettings
from bridge.node import Node
from bridge.recording import SessionRecorder

log = logging.getLogger(__name__)
NodeFactory = Callable[[zenoh.Session, str], Node]


def run_nodes(
    settings: ZenohSettings,
    factories: Sequence[NodeFactory],
    stop: threading.Event | None = None,
    record: Path | None = None,
) -> None:
    """Open one session, start every node, block until ``stop`` is set or SIGINT/SIGTERM arrives.

    ``record``: everything published on the robot's recorded keys (by these nodes or any other on
    the network) goes into that MCAP file, from before the first node starts until the last stops."""
    stop = stop or _stop_on_signals()
    with zenoh.open(settings.to_zenoh()) as session:
        recorder = SessionRecorder(session, settings.robot, record) if record is not None else None
        nodes = [factory(session, settings.robot) for factory in factories]
        for node in nodes:
            node.start()
        log.info("serving %s as %s", ", ".join(n.component for n in nodes), session.info.zid())
        stop.wait()
        for node in reversed(nodes):
            node.close()
        if recorder is not None:
            recorder.close()


def _stop_on_signals() -> threading.Event:
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    return stop
