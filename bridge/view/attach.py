"""What ``--view`` and ``--save`` (bridge.view.options) start: a view node in the verb's own process,
on its Zenoh session, with Rerun's web viewer (its URL printed) and/or an .rrd file.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass

import zenoh

from bridge.runtime import wait_until
from bridge.view.node import ViewNode
from bridge.view.scene import SceneLogger, ViewConfig
from bridge.view.server import ViewerServer, open_stream


@dataclass
class View:
    """A running view: its node, and the viewer's URL where one is served."""

    scene: SceneLogger
    server: ViewerServer | None

    @property
    def url(self) -> str | None:
        return None if self.server is None else self.server.url

    def node(self, session: zenoh.Session, robot: str) -> ViewNode:
        """The node that feeds this view from ``session`` (a NodeFactory for bridge.runtime)."""
        return ViewNode(session, robot, scene=self.scene)

    def hold(self, what: str) -> None:
        """Keep the view up (after the verb's work is done, or as the verb), until Ctrl-C or SIGTERM."""
        print(f"{what}; Ctrl-C to quit", file=sys.stderr, flush=True)
        stop = threading.Event()
        previous = {sig: signal.signal(sig, lambda *_: stop.set()) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            wait_until(stop)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


@contextlib.contextmanager
def opened_view(args: argparse.Namespace) -> Iterator[View | None]:
    """The viewer and/or .rrd file the flags ask for (None: no flag given); ``View.node`` makes the
    node that feeds it, for whichever session the verb runs."""
    if not args.view and args.save is None:
        yield None
        return
    server = ViewerServer(args.view_address, args.view_port) if args.view else None
    try:
        stream = open_stream(server, args.save)
        if server is not None:
            print(f"view: open {server.url}", file=sys.stderr, flush=True)
        try:
            yield View(SceneLogger(stream, ViewConfig(max_hz=args.view_rate)), server)
        finally:
            stream.flush(timeout_sec=10.0)
            stream.disconnect()
            if args.save is not None:
                print(f"view saved to {args.save}", file=sys.stderr)
    finally:
        if server is not None:
            server.close()


@contextlib.contextmanager
def attached_view(session: zenoh.Session, robot: str, args: argparse.Namespace) -> Iterator[View | None]:
    """The view the flags ask for, its node running on ``session`` for ``robot``."""
    with opened_view(args) as view:
        if view is None:
            yield None
            return
        node = view.node(session, robot)
        node.start()
        try:
            yield view
        finally:
            node.close()
