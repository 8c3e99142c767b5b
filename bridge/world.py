"""Scripted dialogues against the real components: the robot's nodes on Zenoh, the real dialogue node.

``RobotService`` runs the camera, vision, NLU and memory nodes on one Zenoh session (listening on a
loopback port) and sets up scenes and teaching from a second, client session — the same key
expressions and the same node code as a deployment across machines. It is long-lived: spaCy, the
NLU model and the feature backbone load once for a whole run of scripts, and each script gets a
fresh memory file. ``ScriptedRobot`` is the checker's ``ScriptRobot`` for one script (and the
demo's robot): it teaches the script's ``knowledge:`` through the real path (camera → vision →
features → memory), then starts the ``DialogueNode`` a deployment runs, and waits on its idle signal.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import socket
import tempfile
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.node import Node, wait_alive
from bridge.nodes.camera import EMPTY_SCENE, CameraNode
from bridge.nodes.dialogue import DialogueNode, PortsHook
from bridge.nodes.memory import MemoryNode
from bridge.ports import Client, CollectedViews, Timeouts, ZenohMemory, collected_views
from bridge.service import ServiceConfig, camera_options, factories
from dialogue.clock import OffsetClock
from dialogue.machine import DialogueManager
from dialogue.ports import KnownLabel, LabelSimilarity, PortError, Ports, Speech, Understood
from dialogue.script import CameraSource, Script, label_of
from gwr.config import LearnerConfig

log = logging.getLogger(__name__)
ROBOT = "scripted"
STARTUP_TIMEOUT_S = 120.0
SCENE_TIMEOUT_S = 20.0
SCENE_FRAMES = 2  # processed frames of the bare table before the user speaks
CLEAR_FRAMES = 40  # at most, until vision has dropped the tracks of an object taken away
APPEAR_FRAMES = 15  # at most, until vision tracks an object brought in


@dataclass(frozen=True)
class TeachingConfig:
    views: int = 30  # the paper's number of views per showing
    timeout_s: float = 60.0


class RobotService:
    """The robot's nodes in this process, reachable over Zenoh; one instance serves many scripts."""

    def __init__(
        self, config: ServiceConfig, teaching: TeachingConfig | None = None, *, paced: bool = True
    ) -> None:
        """``paced``: the camera waits for vision at every frame (scripted tests); the demo runs live."""
        self.config = config
        self.teaching = teaching or TeachingConfig()
        endpoint = f"tcp/127.0.0.1:{_free_port()}"
        self.robot_session = zenoh.open(ZenohSettings(listen=[endpoint], robot=ROBOT).to_zenoh())
        self.client = zenoh.open(ZenohSettings(listen=[], connect=[endpoint], robot=ROBOT).to_zenoh())
        self.nodes: list[Node] = []
        self._memory: MemoryNode | None = None
        self.memory_file: Path | None = None
        self._tmp = tempfile.TemporaryDirectory(prefix="apprentice-dialogues-")
        self._taught: dict[str, CollectedViews] = {}
        self._memories = 0
        self._scene = config.scene
        self.table = TableWatch(self.client)
        try:
            # Paced, every frame is processed, so a script sees the same views on any machine.
            camera = CameraNode(self.robot_session, ROBOT, paced=paced, **camera_options(config))
            others = [f(self.robot_session, ROBOT) for f in factories(["vision", "nlu"], config)]
            for node in (camera, *others):
                node.start()
                self.nodes.append(node)
            for component in ("camera", "vision", "nlu"):
                if not wait_alive(self.client, ROBOT, component, STARTUP_TIMEOUT_S):
                    raise RuntimeError(f"the {component} node did not come up")
        except BaseException:
            self.close()
            raise

    @property
    def backbone(self) -> str:
        from bridge.nodes.vision import VisionNode

        return next(n for n in self.nodes if isinstance(n, VisionNode)).backbone

    def fresh_memory(self, learner: LearnerConfig | None = None) -> Path:
        """Replace the memory node by one on a new, empty file (``memory_file`` instead when set: the
        demo keeps its memory)."""
        if self._memory is not None:
            self._memory.close()
        self._memories += 1
        path = self.memory_file or Path(self._tmp.name) / f"memory-{self._memories}.sqlite"
        self._memory = MemoryNode(self.robot_session, ROBOT, path=path, config=learner)
        self._memory.start()
        if not wait_alive(self.client, ROBOT, "memory", STARTUP_TIMEOUT_S):
            raise RuntimeError("the memory node did not come up")
        return path

    def show(self, scene: str, frames: int | None = None) -> None:
        """Switch what the camera sees, for ``frames`` frames then the bare table when given
        (raises PortError for a scene it cannot open); returns once vision sees the new scene.

        Objects do not teleport: the old object is taken away (the bare table, until vision has
        dropped its tracks) before the new one is brought, as a user would."""
        if self._scene != EMPTY_SCENE:
            self._switch(EMPTY_SCENE, None)
            self.table.wait(lambda objects: not objects, CLEAR_FRAMES)
        self._switch(scene, frames)
        if scene == EMPTY_SCENE:
            self.table.wait(lambda objects: True, SCENE_FRAMES)
        else:
            self.table.wait(lambda objects: any(o.in_view for o in objects), APPEAR_FRAMES)

    def _switch(self, scene: str, frames: int | None) -> None:
        request = protocol.SceneRequest(scene, frames)
        Client(self.client, ROBOT, "camera").call(request, protocol.SceneReply, timeout=120.0)
        self._scene = scene  # a limited showing may still be on: the next show clears the table too

    def teach(self, label: str, scene: str) -> int:
        """Teach ``label`` from one showing of ``scene`` through camera → vision → memory.

        The views of a scene are collected once per service: later scripts teaching from the same
        scene reuse them (the paced camera would give the same views again, at the same cost)."""
        views = self._taught.get(scene)
        if views is None:
            views = self._collect(scene)
            self._taught[scene] = views
        ZenohMemory(self.client, ROBOT, Timeouts()).learn(label, [views])
        return len(views.features)

    def _collect(self, scene: str) -> CollectedViews:
        self.show(scene)
        vision = Client(self.client, ROBOT, "vision")
        request = protocol.CollectRequest(0, self.teaching.views, self.teaching.timeout_s)
        reply = vision.call(request, protocol.CollectReply, self.teaching.timeout_s + 10.0)
        views = collected_views(reply)
        if views is None:
            raise PortError("vision", f"no views of {scene} to teach from ({reply.status})")
        return views

    def close(self) -> None:
        self.table.close()
        if self._memory is not None:
            self._memory.close()
        for node in reversed(self.nodes):
            node.close()
        self.nodes.clear()
        self.client.close()
        self.robot_session.close()
        self._tmp.cleanup()


class TableWatch:
    """What vision reports on ``vision/objects``, for waiting until a scene change has taken effect."""

    def __init__(self, client: zenoh.Session, robot: str = ROBOT) -> None:
        self._objects: tuple[protocol.SeenObject, ...] = ()
        self._frames = 0
        self._stamp = 0.0  # of the newest report
        self._changed = threading.Condition()
        self._subscriber = client.declare_subscriber(
            protocol.key(robot, protocol.VISION_OBJECTS), lambda s: self._update(s.payload.to_bytes())
        )

    def _update(self, payload: bytes) -> None:
        message = protocol.VisionObjects.parse(payload)
        with self._changed:
            self._objects = tuple(o for o in message.objects if o.track_id is not None)
            self._frames += 1
            self._stamp = max(self._stamp, message.stamp)
            self._changed.notify_all()

    @property
    def stamp(self) -> float:
        """The frame stamp of vision's newest report."""
        with self._changed:
            return self._stamp

    def wait(
        self,
        done: Callable[[tuple[protocol.SeenObject, ...]], bool],
        frames: int,
        timeout_s: float = SCENE_TIMEOUT_S,
    ) -> bool:
        """Until a processed frame's tracked objects satisfy ``done``, for at most ``frames`` frames
        (and ``timeout_s``); ``done`` may read ``stamp``."""
        with self._changed:
            start = self._frames
            ok = self._changed.wait_for(
                lambda: self._frames > start and (done(self._objects) or self._frames - start >= frames),
                timeout_s,
            )
            if not ok:
                log.warning("vision processed no frame within %.0f s", timeout_s)
            return ok and done(self._objects)

    def close(self) -> None:
        self._subscriber.undeclare()


class _Said:
    """The manager's Speech port wrapped: keeps the transcript in this process, then passes it on."""

    def __init__(self, inner: Speech, said: list[str]) -> None:
        self.inner = inner
        self.said = said

    def say(self, text: str) -> None:
        self.said.append(text)
        self.inner.say(text)


class ScriptedRobot:
    """One script's robot (the checker's ScriptRobot): the service's nodes, taught the script's
    ``knowledge:`` and showing its ``camera:``, and a dialogue node — the one a deployment runs — with
    the script's settings, a clock a ``wait:`` moves and a fresh manager.

    It adapts the node to the checker's protocol: ``hear`` and ``advance`` are the node's own, passed
    on; the node cannot be the ScriptRobot itself, since its ``said`` counts lines where the checker's
    is the transcript, and ``show``/``known`` go through the service."""

    def __init__(
        self,
        service: RobotService,
        script: Script,
        similarity: LabelSimilarity | None,
        *,
        previews: bool = False,
        ports_hook: PortsHook | None = None,
    ) -> None:
        """``previews`` and ``ports_hook``: as DialogueNode's (the demo keeps the crops it taught)."""
        settings = script.checked_world_settings()
        self.service = service
        learner = LearnerConfig()
        if settings.get("open_set") is False:
            learner = dataclasses.replace(learner, unknown_threshold=float("inf"))
        self.showing_frames: int | None = settings.get("showing_frames")
        service.fresh_memory(learner)
        for item in script.knowledge:
            service.teach(label_of(item.label), str(item.source))
        service.show(str(script.camera), self._frames_of(script.camera))
        self.said: list[str] = []

        def hook(ports: Ports) -> Ports:
            ports = dataclasses.replace(ports, speech=_Said(ports.speech, self.said))
            return ports if ports_hook is None else ports_hook(ports)

        self.node = DialogueNode(
            service.robot_session,
            ROBOT,
            config=script.config(),
            similarity=similarity if settings.get("similarity", True) else None,
            clock=OffsetClock(),
            previews=previews,
            ports_hook=hook,
        )
        self.node.start()
        try:
            self._scene_current()
        except BaseException:
            self.node.close()
            raise

    @property
    def manager(self) -> DialogueManager:
        assert self.node.manager is not None
        return self.node.manager

    @property
    def state(self) -> str:
        return str(self.manager.state)

    def hear(
        self,
        text: str,
        source: str = "typed",
        confidence: float | None = None,
        understood: Understood | None = None,
    ) -> None:
        self.node.hear(text, source, confidence, understood)

    def advance(self, seconds: float) -> None:
        self.node.advance(seconds)

    def show(self, camera: CameraSource) -> None:
        self.service.show(str(camera), self._frames_of(camera))
        self._scene_current()

    def settle(self, timeout_s: float, lines: int = 0) -> bool:
        return self.node.wait_idle(timeout_s, expected=lambda: len(self.said) >= lines)

    def known(self) -> list[KnownLabel]:
        return self.manager.ports.memory.labels()

    def close(self) -> None:
        self.node.close()

    def _scene_current(self) -> None:
        """Until the dialogue's scene comes from vision's newest report (what the camera now shows)."""
        if not self.node.scene_after(self.service.table.stamp, SCENE_TIMEOUT_S):
            log.warning("the dialogue saw no frame within %.0f s", SCENE_TIMEOUT_S)

    def _frames_of(self, camera: CameraSource) -> int | None:
        """``showing_frames``: an object is shown for that many frames, then taken away."""
        return None if camera.empty else self.showing_frames


def robot_factory(
    service: RobotService, similarity: LabelSimilarity | None
) -> Callable[[Script], ScriptedRobot]:
    """The checker's world factory: each script gets a ScriptedRobot on ``service``."""

    def make(script: Script) -> ScriptedRobot:
        return ScriptedRobot(service, script, similarity)

    return make


@contextlib.contextmanager
def open_loopback_pair() -> Iterator[tuple[zenoh.Session, zenoh.Session]]:
    """Two sessions on loopback: the robot's (listening on a free port) and a client connected to it."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    with (
        zenoh.open(ZenohSettings(listen=[endpoint]).to_zenoh()) as server,
        zenoh.open(ZenohSettings(listen=[], connect=[endpoint]).to_zenoh()) as client,
    ):
        yield server, client


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
