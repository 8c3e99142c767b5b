"""The memory node stores and looks labels up as ``nlu.canonical_label`` spells them (issue 17): the
one owner of label normalisation, so a client's "The Mug" is the "mug" the dialogue taught."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bridge import protocol
from bridge.node import RemoteError, request, wait_alive
from bridge.nodes.memory import MemoryNode
from bridge.world import open_loopback_pair

pytestmark = pytest.mark.slow  # a real Zenoh session pair on loopback
ROBOT = "labeltest"
BACKBONE = "test-backbone@0123"


def _learn(label: str, seed: int) -> dict:
    views = 0.5 + 0.05 * np.random.default_rng(seed).standard_normal((20, 32)).astype(np.float32)
    return {"label": label, "features": protocol.encode_array(views), "backbone": BACKBONE}


def test_labels_reach_the_memory_in_their_canonical_spelling(tmp_path: Path) -> None:
    with open_loopback_pair() as (server, client):
        node = MemoryNode(server, ROBOT, path=tmp_path / "memory.sqlite")
        node.start()
        try:
            assert wait_alive(client, ROBOT, "memory", timeout=60)

            def ask(relative: str, payload: dict) -> dict:
                return request(client, protocol.key(ROBOT, relative), payload, timeout=30)

            assert ask(protocol.MEMORY_LEARN, _learn("The  Mug!", 0))["label"] == "mug"
            again = ask(protocol.MEMORY_LEARN, _learn("my mug", 1))
            assert again["label"] == "mug" and not again["created"]
            assert ask(protocol.MEMORY_ALIAS, {"alias": "A Cup", "label": "the mug"})["label"] == "mug"
            labels = ask(protocol.MEMORY_LABELS, {})["labels"]
            assert [(entry["label"], entry["aliases"]) for entry in labels] == [("mug", ["cup"])]
            with pytest.raises(RemoteError) as bad:
                ask(protocol.MEMORY_LEARN, _learn("42 !", 2))
            assert bad.value.code == "malformed"
            assert ask(protocol.MEMORY_FORGET, {"label": "42 !"})["forgotten"] is False
            assert ask(protocol.MEMORY_FORGET, {"label": "THE MUG"}) == {"label": "mug", "forgotten": True}
        finally:
            node.close()
