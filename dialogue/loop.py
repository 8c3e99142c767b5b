"""The one way a dialogue manager is driven: its events run one at a time on a thread of its own.

Whoever feeds the manager (the bridge's dialogue node, the scripted-dialogue checker's in-process
worlds) ``post``s each event; the loop's thread runs them in order, and fires the manager's timers
when their deadline passes on the manager's clock. A driver that must know when the robot has
finished reacting (a scripted dialogue before its next turn, the demo's teacher before its answer)
waits on ``wait_idle``: nothing queued or running, no timer due and no view collection in flight —
or a learning collection that has waited ``AWAIT_OBJECT_S`` for the user to show the object, which
is the user's move.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any, TypeVar

from dialogue.machine import DialogueManager

log = logging.getLogger(__name__)
TICK_S = 0.1  # how often the loop looks at the manager's timers while nothing else happens
POLL_S = 0.02  # wait_idle also looks this often (a port may answer the manager from another thread)
AWAIT_OBJECT_S = 2.0  # no view for this long while learning: the robot waits for the object
CALL_TIMEOUT_S = 120.0
T = TypeVar("T")


class EventLoop:
    """Runs ``manager``'s events on one thread; ``wait_idle`` says when it has settled."""

    def __init__(self, manager: DialogueManager, name: str = "dialogue:events") -> None:
        self.manager = manager
        self._jobs: deque[Callable[[], object]] = deque()
        self._running = False
        self._closed = False
        self._changed = threading.Condition()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def post(self, work: Callable[..., object], *args: Any, **kwargs: Any) -> None:
        """Queue ``work(*args, **kwargs)`` (a manager event, or a port update that raises one)."""
        with self._changed:
            if self._closed:
                return
            self._jobs.append(functools.partial(work, *args, **kwargs))
            self._changed.notify_all()

    def call(self, work: Callable[..., T], *args: Any) -> T:
        """Run ``work(*args)`` on the loop and return its result (or raise its exception) here."""
        done = threading.Event()
        outcome: list[Any] = []

        def run() -> None:
            try:
                outcome.append((True, work(*args)))
            except BaseException as exc:
                outcome.append((False, exc))
            finally:
                done.set()

        self.post(run)
        if not done.wait(CALL_TIMEOUT_S):
            raise TimeoutError("the dialogue's event loop did not run the call")
        ok, value = outcome[0]
        if not ok:
            raise value
        return value

    def wait_idle(
        self,
        timeout: float,
        *,
        ready: Callable[[], bool] | None = None,
        expected: Callable[[], bool] | None = None,
        await_object_s: float = AWAIT_OBJECT_S,
    ) -> bool:
        """Block until the manager is idle (see the module docstring); False after ``timeout`` s.

        ``ready``: must hold first (an input on its way over the network has arrived).
        ``expected``: must hold before a learning collection waiting for the object counts as idle
        (the robot lines a script expects have come); ``await_object_s``: how long that collection
        must have had no view (0 for ports that answer within the call: no view will come)."""
        deadline = time.monotonic() + timeout
        awaiting_since: float | None = None
        with self._changed:
            while True:
                now = time.monotonic()
                # Other events (vision's frames) may come and go meanwhile: the wait is for no view.
                if not self.manager.awaiting_object:
                    awaiting_since = None
                elif awaiting_since is None:
                    awaiting_since = now
                if ready is None or ready():
                    quiet = not self._jobs and not self._running and not self._timer_due()
                    if quiet and not self.manager.busy:
                        return True
                    waited = awaiting_since is not None and now - awaiting_since >= await_object_s
                    if quiet and waited and (expected is None or expected()):
                        return True
                if now >= deadline:
                    return False
                self._changed.wait(min(POLL_S, deadline - now))

    def close(self) -> None:
        """Stop the thread; events still queued are dropped."""
        with self._changed:
            self._closed = True
            self._jobs.clear()
            self._changed.notify_all()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while True:
            with self._changed:
                if not self._jobs:
                    self._changed.wait(TICK_S)
                if self._closed:
                    return
                # A due timer goes first: events may never pause (vision reports every frame).
                if self._timer_due():
                    job: Callable[[], object] = self.manager.tick
                elif self._jobs:
                    job = self._jobs.popleft()
                else:
                    continue
                self._running = True
            try:
                job()
            except Exception:  # the manager answers its own failures; this is a bug in a port update
                log.exception("dialogue event failed")
            finally:
                with self._changed:
                    self._running = False
                    self._changed.notify_all()

    def _timer_due(self) -> bool:
        try:
            deadline = self.manager.next_deadline()
        except RuntimeError:  # the timers changed under us (a port answering from another thread)
            return True
        return deadline is not None and deadline <= self.manager.clock()
