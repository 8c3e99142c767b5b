"""Zenoh session settings: a typed dataclass turned into a ``zenoh.Config``.

Defaults are safe for one machine: listen on loopback only, multicast scouting off. Several
machines use explicit endpoints (``--listen`` / ``--connect``) or a Zenoh JSON5 config file
(TLS, user/password authentication: see docs/DEPLOYMENT.md); command-line overrides win.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import zenoh

Mode = Literal["peer", "client", "router"]
LOOPBACK_ANY_PORT = "tcp/127.0.0.1:0"
DEFAULT_ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"


@dataclass
class ZenohSettings:
    """Where a node's session listens and what it connects to."""

    mode: Mode = "peer"
    listen: list[str] = field(default_factory=lambda: [LOOPBACK_ANY_PORT])
    connect: list[str] = field(default_factory=list)
    multicast_scouting: bool = False
    config_file: Path | None = None
    robot: str = "local"

    def to_zenoh(self) -> zenoh.Config:
        """The Zenoh config: the file (if any) first, then these settings on top."""
        conf = zenoh.Config.from_file(str(self.config_file)) if self.config_file else zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        # An empty list must reach Zenoh too: left out, Zenoh listens on tcp/[::]:0, every interface.
        if self.listen or self.config_file is None:
            conf.insert_json5("listen/endpoints", json.dumps(self.listen))
        if self.connect:
            conf.insert_json5("connect/endpoints", json.dumps(self.connect))
        return conf

    @classmethod
    def from_args(
        cls, *, listen: list[str] | None, connect: list[str] | None, **kwargs: object
    ) -> ZenohSettings:
        """Settings from CLI flags. ``--connect`` alone means: do not listen on a port of our own, so
        the session is a Zenoh *client*, whose traffic all goes through what it connects to. (A peer
        without a listener is unreachable for the other peers, and a router does not forward between
        peers, so two such peers on one router would never hear each other: measured, 0 of 80.)"""
        settings = cls(**kwargs)  # type: ignore[arg-type]
        if connect:
            settings.connect = list(connect)
            settings.listen = list(listen or [])
            if not listen:
                settings.mode = "client"
        elif listen:
            settings.listen = list(listen)
        return settings
