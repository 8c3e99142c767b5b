"""The service's node set: one typed config, and a factory per node name (``serve --nodes``).

The same factories build every deployment: all nodes in one process (``chat``, ``demo``), any subset
per process (``serve --nodes``), or the robot's nodes under a scripted-dialogue runner.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import zenoh

from bridge.node import Node
from bridge.paths import memory_path, state_dir
from dialogue.config import DialogueConfig
from vision.sources.spec import EMPTY_SCENE

if TYPE_CHECKING:
    from nlu import NLUConfig

NodeFactory = Callable[[zenoh.Session, str], Node]


@dataclass
class ServiceConfig:
    scene: str = EMPTY_SCENE  # what the camera node shows
    rate_hz: float = 15.0
    camera_downscale: int = 1  # 2: publish 320x240 from a 640x480 source
    camera_compressed: bool = False  # JPEG colour + PNG depth on camera/rgbd (vision decodes either)
    memory: Path = field(default_factory=memory_path)
    nlu: NLUConfig = field(default_factory=lambda: _nlu_config("rasa"))
    features: str = "default"
    similarity: bool = (
        True  # word-embedding label similarity in the dialogue ("is a cup the same as the mug?")
    )
    dialogue: DialogueConfig = field(default_factory=DialogueConfig)  # chat: longer typed answer time-out


def _nlu_config(backend: str) -> NLUConfig:
    from nlu import NLUConfig  # imported when needed: loading spaCy takes seconds

    return NLUConfig(backend=backend, state_dir=state_dir())


def _camera(config: ServiceConfig) -> NodeFactory:
    from bridge.nodes.camera import CameraNode

    return lambda session, robot: CameraNode(session, robot, **camera_options(config))


def camera_options(config: ServiceConfig) -> dict[str, Any]:
    """The camera node's keyword arguments from the service config."""
    from vision.frame import FrameEncoding

    return {
        "scene": config.scene,
        "rate_hz": config.rate_hz,
        "downscale": config.camera_downscale,
        "encoding": FrameEncoding.compressed() if config.camera_compressed else FrameEncoding(),
    }


def _vision(config: ServiceConfig) -> NodeFactory:
    from bridge.nodes.vision import VisionNode

    return lambda session, robot: VisionNode(session, robot, features=config.features)


def _memory(config: ServiceConfig) -> NodeFactory:
    from bridge.nodes.memory import MemoryNode

    return lambda session, robot: MemoryNode(session, robot, path=config.memory)


def _nlu(config: ServiceConfig) -> NodeFactory:
    from bridge.nodes.nlu import NLUNode

    return lambda session, robot: NLUNode(session, robot, config=config.nlu)


def _dialogue(config: ServiceConfig) -> NodeFactory:
    from bridge.nodes.dialogue import DialogueNode
    from dialogue.similarity import EmbeddingSimilarity

    similarity = EmbeddingSimilarity() if config.similarity else None
    return lambda session, robot: DialogueNode(session, robot, config=config.dialogue, similarity=similarity)


def _echo(config: ServiceConfig) -> NodeFactory:
    from bridge.nodes.echo import EchoNode

    return EchoNode


FACTORIES: dict[str, Callable[[ServiceConfig], NodeFactory]] = {
    "camera": _camera,
    "vision": _vision,
    "memory": _memory,
    "nlu": _nlu,
    "dialogue": _dialogue,
    "echo": _echo,
}
ALL = ("camera", "vision", "memory", "nlu", "dialogue")


def factories(names: list[str], config: ServiceConfig) -> list[NodeFactory]:
    unknown = [n for n in names if n not in FACTORIES]
    if unknown:
        raise ValueError(f"unknown node(s) {', '.join(unknown)}; known: {', '.join(FACTORIES)}")
    return [FACTORIES[name](config) for name in names]
