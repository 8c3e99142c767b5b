"""One node per component. ``NODES`` maps the names accepted by ``apprentice serve --nodes``."""

from __future__ import annotations

from bridge.node import Node
from bridge.nodes.echo import EchoNode

NODES: dict[str, type[Node]] = {
    "echo": EchoNode,
}
