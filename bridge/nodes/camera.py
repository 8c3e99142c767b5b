"""The camera node: publishes the frames of a source (synthetic scene, PCD, bag, recording, RealSense).

Frames go out on ``camera/rgbd`` at ``rate_hz`` with congestion control DROP, so the camera never
waits for a slow consumer. A short finite source (a synthetic showing, one PCD file) is looped — the
user keeps moving the object in front of the robot — while a long one (a recording) ends. The
``camera/scene`` queryable switches the source, which scripted dialogues and the demo use to change
what the robot sees; with ``"frames": N`` the scene is shown for N frames and then the camera shows
``"then"`` (default the bare table): the user takes the object away.

``downscale`` publishes 1/N of the source's resolution (as a camera's QVGA mode) and ``encoding`` the
frame's wire form: raw by default, or compressed (JPEG colour, lossless PNG depth: 320×240 goes from
384 KB to ~75 KB) for a thin link or a recording small enough to ship. Vision decodes either.

``paced=True`` is for scripted dialogues: the camera publishes the next frame only once vision has
reported the previous one on ``vision/objects`` (or after ``pace_timeout_s``), so every frame is
processed and a dialogue sees the same views however loaded the machine is. A real camera never
waits; chat, serve and the demo run unpaced.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Iterator

import zenoh

from bridge import protocol
from bridge.node import Node, Payload
from bridge.protocol import ProtocolError
from vision.frame import FrameEncoding, RGBDFrame, downscale, encode_frame
from vision.sources import SourceError, open_source
from vision.sources.base import Source
from vision.sources.spec import EMPTY_SCENE

log = logging.getLogger(__name__)
LOOP_LIMIT = 300  # frames a looped source may have (a synthetic showing has 30)
CACHED_SCENES = 16  # showings kept in memory (a 30-frame 640x480 showing is ~65 MB)
FINITE_KINDS = tuple(f"{s}:" for s in ("synthetic", "pcd", "images"))  # short, looped; others play once
__all__ = ["EMPTY_SCENE", "FINITE_KINDS", "CameraNode", "Showing"]


class CameraNode(Node):
    component = "camera"

    def __init__(
        self,
        session: zenoh.Session,
        robot: str,
        *,
        scene: str,
        rate_hz: float = 15.0,
        paced: bool = False,
        pace_timeout_s: float = 2.0,
        downscale: int = 1,
        encoding: FrameEncoding | None = None,
    ) -> None:
        super().__init__(session, robot)
        if rate_hz <= 0 or pace_timeout_s <= 0:
            raise ValueError("rate_hz and pace_timeout_s must be positive")
        if downscale not in (1, 2, 4):
            raise ValueError(f"downscale must be 1, 2 or 4, got {downscale}")
        self.period = 1.0 / rate_hz
        self.downscale = downscale
        self.encoding = encoding or FrameEncoding()
        self.paced, self.pace_timeout_s = paced, pace_timeout_s
        self._scene = scene
        self._cache: OrderedDict[str, Showing] = OrderedDict()
        self._frames: Iterator[RGBDFrame] = self._open(scene)
        self._switch = threading.Lock()
        self._processed = threading.Condition()
        self._processed_stamp = 0.0  # newest frame stamp vision reported (paced mode)
        self.published = 0

    def setup(self) -> None:
        self._publisher = self.publisher(protocol.CAMERA_RGBD, drop_when_congested=True)
        self.serve(protocol.CAMERA_SCENE, self._on_scene)
        if self.paced:
            self.subscribe(protocol.VISION_OBJECTS, self._on_objects, latest_only=True)
        self._spawn("camera:publish", self._publish_loop)

    def _open(self, scene: str) -> Iterator[RGBDFrame]:
        if not scene.startswith(FINITE_KINDS):
            return _play_once(open_source(scene), self.downscale)
        showing = self._cache.get(scene)
        if showing is None:
            showing = self._cache[scene] = Showing(open_source(scene), self.downscale)
            while len(self._cache) > CACHED_SCENES:
                self._cache.popitem(last=False)
        self._cache.move_to_end(scene)
        return showing.play()

    def _on_scene(self, payload: Payload) -> protocol.SceneReply:
        request = protocol.SceneRequest.parse(payload)
        scene, frames = request.scene, request.frames
        stream = self._first_checked(scene)
        if frames is not None:
            stream = itertools.chain(itertools.islice(stream, frames), self._first_checked(request.then))
        with self._switch:
            self._scene = scene
            self._frames = stream
        return protocol.SceneReply(scene, self.published)

    def _first_checked(self, scene: str) -> Iterator[RGBDFrame]:
        """The scene's frames, its first one read here so a bad scene fails in the reply, not later."""
        try:
            frames = self._open(scene)
            first = next(frames)
        except (SourceError, StopIteration) as exc:
            raise ProtocolError("bad_scene", f"{scene}: {exc or 'no frames'}") from None
        return itertools.chain([first], frames)

    def _on_objects(self, payload: Payload) -> None:
        stamp = protocol.VisionObjects.parse(payload).stamp
        with self._processed:
            self._processed_stamp = max(self._processed_stamp, stamp)
            self._processed.notify_all()

    def _wait_processed(self, stamp: float) -> None:
        """Paced mode: until vision reported the frame stamped ``stamp`` (or the pace time-out)."""
        with self._processed:
            self._processed.wait_for(lambda: self._processed_stamp >= stamp, self.pace_timeout_s)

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
                self._publisher.put(encode_frame(frame, self.encoding))
            except zenoh.ZError:  # the node is closing: its publisher is gone
                break
            self.published += 1
            if self.paced:
                self._wait_processed(frame.stamp)
                continue
            next_time += self.period
            self.stopping.wait(max(0.0, next_time - time.monotonic()))
            next_time = max(next_time, time.monotonic() - self.period)


class Showing:
    """A short source's frames, rendered (or read) once and looped: a showing switched away from
    part-way is rendered on from where it stopped when shown again, so no frame is rendered twice."""

    def __init__(self, source: Source, factor: int = 1) -> None:
        """``factor``: frames are kept downscaled by it, so a looped showing is downscaled once."""
        self._source = source
        self._factor = factor
        self._frames = source.frames()
        self._kept: list[RGBDFrame] = []
        self._ended = False
        self._lock = threading.Lock()  # the scene handler and the publishing thread both read frames

    def _frame(self, i: int) -> RGBDFrame | None:
        with self._lock:
            while len(self._kept) <= i and not self._ended:
                frame = next(self._frames, None)
                if frame is None or len(self._kept) >= LOOP_LIMIT:
                    self._ended = True
                    self._source.close()
                else:  # without the ground-truth metadata, which never goes on the wire
                    bare = RGBDFrame(frame.color, frame.depth, frame.intrinsics, frame.stamp, frame.frame_id)
                    self._kept.append(downscale(bare, self._factor))
            return self._kept[i] if i < len(self._kept) else None

    def play(self) -> Iterator[RGBDFrame]:
        """The frames from the first, looping; a source without frames ends at once."""
        i = 0
        while (frame := self._frame(i)) is not None or i > 0:
            if frame is None:
                i = 0
                continue
            yield frame
            i += 1


def _play_once(source: Source, factor: int) -> Iterator[RGBDFrame]:
    with source:
        for frame in source.frames():
            yield downscale(frame, factor)
