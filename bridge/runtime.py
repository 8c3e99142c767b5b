"""Run a set of nodes on one Zenoh session until asked to stop (a signal, or an Event).

SIGINT or SIGTERM ends the process within 2 s at any moment. While the nodes are being built (a
first start trains Rasa for minutes) both keep their default action, so the kernel ends the process
at once, whatever C code it is in (loading spaCy holds the interpreter for seconds: a Python handler
would run late); nothing is lost by that: Rasa's processes die with ours (``nlu.rasa_env``) and the
memory is crash-safe. Once running, a signal closes the nodes in order, under a deadline: a timer
exits at ``SHUTDOWN_S`` and, should Python itself be stuck, SIGALRM's default action just after;
the process then exits at once (status 0), without the seconds of interpreter finalisation.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

import zenoh

from bridge.config import ZenohSettings
from bridge.node import Node
from bridge.recording import SessionRecorder

log = logging.getLogger(__name__)
SHUTDOWN_S = 1.5  # a signal ends the process by then, whatever it was doing (the promise is 2 s)
_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_WAKE_S = 0.2  # how late a signal taken by another thread may be handled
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
    signals = None
    if stop is None:
        signals = _Signals()
        stop = signals.stop
    with zenoh.open(settings.to_zenoh()) as session:
        recorder = SessionRecorder(session, settings.robot, record) if record is not None else None
        nodes = [factory(session, settings.robot) for factory in factories]
        for node in nodes:
            node.start()
        if signals is not None:
            signals.started()
        log.info("serving %s as %s", ", ".join(n.component for n in nodes), session.info.zid())
        wait_until(stop)
        for node in reversed(nodes):
            node.close()
        if recorder is not None:
            recorder.close()
    if signals is not None:
        signals.finish()


def wait_until(event: threading.Event) -> None:
    """Block the main thread until ``event`` is set, and still take Ctrl-C or SIGTERM at once.

    CPython runs a signal's Python handler (KeyboardInterrupt too) only in the main thread, once it
    is back in the interpreter. The kernel may hand a process's signal to any of its threads (Zenoh's,
    torch's, a reader's); then a main thread asleep in an untimed ``Event.wait()`` never wakes to run
    the handler, and Ctrl-C does nothing (shown by steering SIGINT to another thread). Waking every
    ``_WAKE_S`` lets the handler run wherever the signal landed."""
    while not event.wait(_WAKE_S):
        pass


class _Signals:
    """SIGINT/SIGTERM: the default action while starting; once running, set ``stop`` under a deadline."""

    def __init__(self) -> None:
        self.stop = threading.Event()
        for signum in _SIGNALS:
            signal.signal(signum, signal.SIG_DFL)

    def started(self) -> None:
        for signum in _SIGNALS:
            signal.signal(signum, self._on_signal)

    def finish(self) -> None:
        """Everything is closed: exit now, skipping the interpreter's finalisation (tearing down
        Zenoh's runtime and the loaded models takes seconds, past what a signal allows)."""
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)

    def _on_signal(self, signum: int, _frame: object) -> None:
        if not self.stop.is_set():
            deadline = threading.Timer(SHUTDOWN_S, _exit_now, args=(signum,))
            deadline.daemon = True
            deadline.start()
            signal.setitimer(signal.ITIMER_REAL, SHUTDOWN_S + 0.3)
        self.stop.set()


def _exit_now(signum: int) -> None:
    log.warning("still stopping %.1f s after %s: exiting now", SHUTDOWN_S, signal.Signals(signum).name)
    logging.shutdown()
    os._exit(128 + signum)
