"""The camera node: publishes the frames of a source (synthetic scene, PCD, bag, recording, RealSense).

Frames go out on ``camera/rgbd`` at ``rate_hz`` with congestion control DROP, so the camera never
waits for a slow consumer. A short finite source (a synthetic showing, one PCD file) is looped — the
user keeps moving the object in front of the robot — while a long one (a recording) ends. The
``camera/scene`` queryable switches the source, which scripted dialogues and the demo use to change
what the robot sees.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator
from typing import Any

import zenoh

from bridge import protocol
from bridge.node import Node, Payload
from bridge.protocol import ProtocolError
from vision.frame import RGBDFrame, encode_frame
from vision.sources import SourceError, open_source

log = logging.getLogger(__name__)
LOOP_LIMIT = 300  # frames kept to loop a finite source; longer sources play once
CACHED_SCENES = 8  # finite sources kept in memory (a 30-frame showing is ~45 MB)


class CameraNode(Node):
    component = "camera"

    def __init__(self, session: zenoh.Session, robot: str, *, scene: str, rate_hz: float = 15.0) -> None:
        super().__init__(session, robot)
        if rate_hz <= 0:
            raise ValueError("rate_hz must be positive")
        self.period = 1.0 / rate_hz
        self._scene = scene
        self._cache: OrderedDict[str, list[RGBDFrame]] = OrderedDict()
        self._frames: Iterator[RGBDFrame] = self._open(scene)
        self._switch = threading.Lock()
        self.published = 0

    def setup(self) -> None:
        self._publisher = self.publisher(protocol.CAMERA_RGBD, drop_when_congested=True)
        self.serve(protocol.CAMERA_SCENE, self._on_scene)
        self._spawn("camera:publish", self._publish_loop)

    def _open(self, scene: str) -> Iterator[RGBDFrame]:
        cached = self._cache.get(scene)
        if cached is not None:
            self._cache.move_to_end(scene)
            return itertools.cycle(cached)
        return self._looping(scene, open_source(scene))

    def _looping(self, scene: str, source: Any) -> Iterator[RGBDFrame]:
        """Yield the source's frames; if it ends within LOOP_LIMIT frames, keep them and loop forever."""
        kept: list[RGBDFrame] = []
        with source:
            for frame in source.frames():
                if len(kept) <= LOOP_LIMIT:
                    kept.append(frame)
                yield frame
        if not kept or len(kept) > LOOP_LIMIT:
            return
        self._cache[scene] = kept  # showing it again costs no rendering
        while len(self._cache) > CACHED_SCENES:
            self._cache.popitem(last=False)
        yield from itertools.cycle(kept)

    def _on_scene(self, payload: Payload) -> dict[str, Any]:
        request = protocol.loads_object(protocol.CAMERA_SCENE, payload)
        scene = request.get("scene")
        if not isinstance(scene, str) or not scene:
            raise ProtocolError("malformed", f"{protocol.CAMERA_SCENE}: 'scene' must be a source spec")
        try:
            frames = self._open(scene)
            first = next(frames)  # fail here, in the reply, rather than in the publishing thread
        except (SourceError, StopIteration) as exc:
            raise ProtocolError("bad_scene", f"{scene}: {exc or 'no frames'}") from None
        with self._switch:
            self._scene = scene
            self._frames = _prepend(first, frames)
        return {"scene": scene, "published": self.published}

    def _publish_loop(self) -> None:
        next_time = time.monotonic()
        while not self.stopping.is_set():
            with self._switch:
                frame = next(self._frames, None)
            if frame is None:
                log.info("camera source %s ended", self._scene)
                self.stopping.wait(self.period)
                continue
            frame.stamp = time.time()
            try:
                self._publisher.put(encode_frame(frame))
            except zenoh.ZError:  # the node is closing: its publisher is gone
                break
            self.published += 1
            next_time += self.period
            self.stopping.wait(max(0.0, next_time - time.monotonic()))
            next_time = max(next_time, time.monotonic() - self.period)


def _prepend(first: RGBDFrame, rest: Iterator[RGBDFrame]) -> Iterator[RGBDFrame]:
    yield first
    yield from rest
