"""The node runtime: one Zenoh session per process, nodes declared on it, handlers on worker threads.

A node's lifecycle is ``start()`` (``setup()`` declares its subscribers, queryables and
publishers, then the liveliness token goes last, so a node seen alive can serve) and ``close()``
(undeclare everything, join workers).
Handlers never run on Zenoh's own threads: each subscription and queryable feeds a channel that a
worker thread drains, so a slow handler only delays its own key. Every payload goes through the
validation of bridge.protocol inside ``_guard``: a malformed message is answered with an error
reply (queryables) or dropped with one log line and an event on ``errors`` (subscriptions), and
the node keeps serving.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any, ClassVar, TypeVar

import zenoh

from bridge import protocol
from bridge.protocol import Message, ProtocolError

log = logging.getLogger(__name__)

FIFO_CAPACITY = 256
LIVELINESS_QUERY_S = 1.0  # how long a vanished token's presence is checked before it counts as down
Payload = bytes
Reply = Message | dict[str, Any]
R = TypeVar("R", bound=Message)


class RemoteError(RuntimeError):
    """A queryable answered with an error reply."""

    def __init__(self, key: str, code: str, message: str) -> None:
        super().__init__(f"{key}: {code}: {message}")
        self.code = code


class RequestTimeout(TimeoutError):
    """Nobody answered a query in time (the component is down or too slow)."""


class Node:
    """Base class of every component node. Subclasses set ``component`` and implement ``setup``."""

    component: ClassVar[str] = "node"

    def __init__(self, session: zenoh.Session, robot: str = protocol.DEFAULT_ROBOT) -> None:
        self.session = session
        self.robot = robot
        self._declared: list[Any] = []
        self._workers: list[threading.Thread] = []
        self._inputs: dict[str, tuple[zenoh.Subscriber, threading.Thread]] = {}  # by relative key
        self.stopping = threading.Event()

    # --- lifecycle -----------------------------------------------------------------------------

    def start(self) -> None:
        self.setup()
        # The token goes last: when others see the node alive, it is ready to serve.
        token = self.session.liveliness().declare_token(protocol.alive_key(self.robot, self.component))
        self._declared.append(token)
        log.info("%s node up on robot %r", self.component, self.robot)

    def setup(self) -> None:
        """Declare subscriptions, queryables and publishers."""

    def close(self) -> None:
        """Stop: inputs first (which ends the workers they feed), then the workers, then the publishers
        — a publisher undeclared while a worker is in its ``put`` fails with "Already borrowed"."""
        self.stopping.set()
        publishers = [e for e in self._declared if isinstance(e, zenoh.Publisher)]
        _undeclare(e for e in reversed(self._declared) if not isinstance(e, zenoh.Publisher))
        for worker in self._workers:
            worker.join(timeout=2.0)
        self._workers.clear()
        _undeclare(reversed(publishers))
        self._declared.clear()

    def drain(self, relatives: Iterable[str], timeout: float) -> None:
        """Stop taking samples on ``relatives`` and let their handlers finish the ones already received
        (at most ``timeout`` seconds in all), before ``close``: for a node that must not lose what it
        was sent (a saved view). A drop-oldest subscription drops what it holds when it goes."""
        deadline = time.monotonic() + timeout
        inputs = [self._inputs.pop(relative) for relative in relatives]
        for subscriber, _ in inputs:
            self._declared.remove(subscriber)
            subscriber.undeclare()
        for _, worker in inputs:
            worker.join(max(0.0, deadline - time.monotonic()))

    def __enter__(self) -> Node:
        self.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    # --- declarations --------------------------------------------------------------------------

    def key(self, relative: str) -> str:
        return protocol.key(self.robot, relative)

    def publisher(self, relative: str, *, drop_when_congested: bool = False) -> zenoh.Publisher:
        """A publisher; frames use ``drop_when_congested`` so a slow consumer never stalls the camera."""
        congestion = zenoh.CongestionControl.DROP if drop_when_congested else zenoh.CongestionControl.BLOCK
        # Frames also go "express" (not batched): measured the best peak rate and p95 (docs/DEPLOYMENT.md).
        pub = self.session.declare_publisher(
            self.key(relative), congestion_control=congestion, express=drop_when_congested
        )
        self._declared.append(pub)
        return pub

    def subscribe(
        self, relative: str, handler: Callable[[Payload], None], *, latest_only: bool = False, keep: int = 1
    ) -> None:
        """Run ``handler(payload)`` for each sample; ``latest_only`` keeps just the ``keep`` newest
        waiting for the handler (drop-oldest), so a slow handler never holds the publisher back."""
        channel: Any = (
            zenoh.handlers.RingChannel(keep) if latest_only else zenoh.handlers.FifoChannel(FIFO_CAPACITY)
        )
        subscriber = self.session.declare_subscriber(self.key(relative), channel)
        self._declared.append(subscriber)

        def drain() -> None:
            for sample in subscriber.handler:
                self._guard(relative, functools.partial(handler, sample.payload.to_bytes()))

        self._inputs[relative] = (subscriber, self._spawn(f"{self.component}:{relative}", drain))

    def serve(self, relative: str, handler: Callable[[Payload], Reply], *, concurrent: int = 1) -> None:
        """Answer queries on ``relative`` with ``handler(payload) -> reply message``.

        ``concurrent`` > 1 answers each query on its own thread, at most that many at once (a query
        beyond is answered ``busy``): for a handler that waits (a collection), so that one request
        cannot hold the key while a newer one waits behind it."""
        queryable = self.session.declare_queryable(
            self.key(relative), zenoh.handlers.FifoChannel(FIFO_CAPACITY)
        )
        self._declared.append(queryable)
        slots = threading.BoundedSemaphore(concurrent)

        def answer(query: zenoh.Query) -> None:
            with query:  # leaving the block finalises the query, so the caller stops waiting
                self._answer(relative, query, handler)

        def answer_then_free(query: zenoh.Query) -> None:
            try:
                answer(query)
            finally:
                slots.release()

        def drain() -> None:
            for query in queryable.handler:
                if concurrent == 1:
                    answer(query)
                elif slots.acquire(blocking=False):
                    threading.Thread(target=answer_then_free, args=(query,), daemon=True).start()
                else:
                    with query:
                        busy = ProtocolError("busy", f"{relative}: {concurrent} requests already running")
                        query.reply_err(busy.encode_reply())

        self._spawn(f"{self.component}:{relative}", drain)

    # --- internals -----------------------------------------------------------------------------

    def _answer(self, relative: str, query: zenoh.Query, handler: Callable[[Payload], Reply]) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        try:
            reply = handler(payload)
        except ProtocolError as exc:
            log.warning("%s: rejected a request on %s: %s", self.component, relative, exc)
            query.reply_err(exc.encode_reply())
        except Exception as exc:
            log.exception("%s: request on %s failed", self.component, relative)
            query.reply_err(ProtocolError("internal", str(exc)).encode_reply())
        else:
            body = reply.encode() if isinstance(reply, Message) else protocol.dumps(reply)
            query.reply(self.key(relative), body)

    def _guard(self, relative: str, work: Callable[[], None]) -> None:
        try:
            work()
        except ProtocolError as exc:
            log.warning("%s: dropped a message on %s: %s", self.component, relative, exc)
            self._report(relative, exc)
        except Exception as exc:
            log.exception("%s: handler for %s failed", self.component, relative)
            self._report(relative, ProtocolError("internal", str(exc)))

    def _report(self, relative: str, error: ProtocolError) -> None:
        if relative == protocol.ERRORS:  # a bad error event is not answered by another: no echo loop
            return
        event = protocol.ErrorEvent(self.component, relative, error.code, str(error))
        self.session.put(self.key(protocol.ERRORS), event.encode())

    def _spawn(self, name: str, target: Callable[[], None]) -> threading.Thread:
        worker = threading.Thread(target=target, name=name, daemon=True)
        worker.start()
        self._workers.append(worker)
        return worker


def request(session: zenoh.Session, key: str, payload: dict[str, Any], timeout: float) -> dict[str, Any]:
    """Query ``key`` with a JSON payload and return the first reply's JSON object (untyped: for
    tools and tests; nodes and ports use ``call``).

    Raises RemoteError for an error reply and RequestTimeout when nobody answers in time.
    """
    raw = _first_reply(session, key, protocol.dumps(payload), timeout)
    return protocol.loads_object(key, raw, max(protocol.REPLY_SIZE.values()))


def call(session: zenoh.Session, robot: str, message: Message, answer: type[R], timeout: float) -> R:
    """Send a request message to its queryable and parse the reply as ``answer``.

    Raises RemoteError for an error reply (or a reply that breaks its contract, code as the
    ProtocolError's) and RequestTimeout when nobody answers in time.
    """
    relative = type(message).KEY
    raw = _first_reply(session, protocol.key(robot, relative), message.encode(), timeout)
    try:
        return answer.parse(raw)
    except ProtocolError as exc:
        raise RemoteError(relative, exc.code, f"bad reply: {exc}") from None


def _first_reply(session: zenoh.Session, key: str, payload: bytes, timeout: float) -> bytes:
    for reply in session.get(key, payload=payload, timeout=timeout):
        if reply.ok is not None:
            return reply.ok.payload.to_bytes()
        assert reply.err is not None
        code, message = protocol.reply_error(reply.err.payload.to_bytes())
        raise RemoteError(key, code, message)
    raise RequestTimeout(f"no reply from {key} within {timeout:.1f} s")


class AliveWatch:
    """Calls ``on_change(component, alive)`` for every node appearing or vanishing (history included).

    The rule follows the real token's presence, not the events: a token that disappears while another
    with the same key remains (a client declared and undeclared a copy) is no outage, so a vanishing
    token is confirmed by a liveliness query before it is reported. Events are handled on a thread of
    the watch's own, never on Zenoh's callback threads (which must not query)."""

    def __init__(self, session: zenoh.Session, robot: str, on_change: Callable[[str, bool], None]) -> None:
        self.session = session
        self.on_change = on_change
        self._prefix = protocol.alive_key(robot, "")
        self._subscriber = session.liveliness().declare_subscriber(
            protocol.alive_key(robot, "*"), zenoh.handlers.FifoChannel(FIFO_CAPACITY), history=True
        )
        self._thread = threading.Thread(target=self._run, name="alive-watch", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        for sample in self._subscriber.handler:
            component = str(sample.key_expr)[len(self._prefix) :]
            up = sample.kind == zenoh.SampleKind.PUT
            if not up and self.present(str(sample.key_expr)):
                log.warning("a copy of the %s token vanished while the token remains: no outage", component)
                continue
            try:
                self.on_change(component, up)
            except Exception:
                log.exception("liveliness handler for %s failed", component)

    def present(self, key: str) -> bool:
        """Whether a token on ``key`` is still declared somewhere on the network."""
        try:
            replies = self.session.liveliness().get(key, timeout=LIVELINESS_QUERY_S)
            return any(reply.ok is not None for reply in replies)
        except zenoh.ZError:  # the session is closing
            return False

    def undeclare(self) -> None:
        self._subscriber.undeclare()  # ends the handler's iteration, so the thread ends
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=2.0)


def watch_alive(session: zenoh.Session, robot: str, on_change: Callable[[str, bool], None]) -> AliveWatch:
    """Watch the liveliness of ``robot``'s nodes (see AliveWatch); undeclare the result to stop."""
    return AliveWatch(session, robot, on_change)


def wait_alive(session: zenoh.Session, robot: str, component: str, timeout: float) -> bool:
    """Block until ``component``'s liveliness token is visible (its node is ready), or time out."""
    arrived = threading.Event()

    def changed(name: str, up: bool) -> None:
        if up and name == component:
            arrived.set()

    watcher = watch_alive(session, robot, changed)
    try:
        return arrived.wait(timeout)
    finally:
        watcher.undeclare()


def _undeclare(entities: Iterable[Any]) -> None:
    for entity in entities:
        try:
            entity.undeclare()
        except zenoh.ZError as exc:  # already gone with a closed session
            log.debug("undeclare failed: %s", exc)
