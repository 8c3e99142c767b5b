"""The vision node: segment-track-mask on every camera frame, and view collection with features.

Frames arrive on ``camera/rgbd`` through a drop-oldest subscription: when the pipeline is slower
than the camera, it skips to the newest frame instead of falling behind. Each processed frame is
published on ``vision/objects``. A ``vision/collect`` request gathers the accepted 224×224 views of
the object of interest (progress on ``vision/progress``) and answers with their features, extracted
in one batch when the collection ends.
"""

from __future__ import annotations

import base64
import io
import logging
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import zenoh
from PIL import Image

from bridge import protocol
from bridge.node import Node, Payload
from vision.features import FeatureExtractor, FeatureInput, make_extractor
from vision.pipeline import FrameResult, ObjectReport, PipelineConfig, VisionPipeline
from vision.preprocess import View
from vision.streaming import BackgroundExtraction

log = logging.getLogger(__name__)
COLLECT_WORKERS = 4


@dataclass(frozen=True)
class CollectConfig:
    """When a collection gives up before its time-out (in processed frames, about 1 s at 15 Hz)."""

    absent_frames: int = 15  # no object in view: "no_object" before any view, "lost" after some
    ambiguous_frames: int = 15  # several objects, none being moved


@dataclass
class Collection:
    request_id: int
    needed: int
    track_id: int | None
    preview: bool = False
    wait_for_object: bool = False  # do not end with "no_object" before the time-out
    views: list[View] = field(default_factory=list)
    absent: int = 0
    ambiguous: int = 0
    status: str | None = None  # set when the collection ends early
    done: threading.Event = field(default_factory=threading.Event)
    extraction: BackgroundExtraction | None = None  # features extracted while the views arrive


class VisionNode(Node):
    component = "vision"

    def __init__(
        self,
        session: zenoh.Session,
        robot: str,
        *,
        pipeline: PipelineConfig | None = None,
        features: FeatureExtractor | str = "default",
        collect: CollectConfig | None = None,
    ) -> None:
        super().__init__(session, robot)
        self.pipeline = VisionPipeline(pipeline)
        self.extractor = make_extractor(features) if isinstance(features, str) else features
        log.info("features: %s", self.extractor.describe())
        self.collect_config = collect or CollectConfig()
        self._collection: Collection | None = None
        self._lock = threading.Lock()
        self.frames_processed = 0
        self._extract_pool = ThreadPoolExecutor(1, thread_name_prefix="features")
        self._seen_tracks: frozenset[int] = frozenset()  # the track ids of the newest processed frame
        self.judge = SceneJudge(self.pipeline.config.tracker.confirm_frames)

    @property
    def backbone(self) -> str:
        return self.extractor.identity

    def setup(self) -> None:
        self._objects = self.publisher(protocol.VISION_OBJECTS)
        self._progress = self.publisher(protocol.VISION_PROGRESS)
        self.subscribe(protocol.CAMERA_RGBD, self._on_frame, latest_only=True)
        self.subscribe(protocol.VISION_CANCEL, self._on_cancel)
        # Each request on its own thread: a newer one supersedes a running one instead of queueing
        # behind it (one request of 120 s must not keep "what is this?" waiting).
        self.serve(protocol.VISION_COLLECT, self._on_collect, concurrent=COLLECT_WORKERS)

    def close(self) -> None:
        """A collection still waiting ends ``failed`` first, so its request thread answers and ends
        instead of outliving the node's session."""
        with self._lock:
            if self._collection is not None:
                self._finish(self._collection, "failed")
        super().close()

    # --- frames ---------------------------------------------------------------------------------

    def _on_frame(self, payload: Payload) -> None:
        frame = protocol.parse_frame(payload)
        result = self.pipeline.process(frame)
        self.frames_processed += 1
        self._seen_tracks = frozenset(o.track_id for o in result.objects if o.track_id is not None)
        scene = self.judge.decide(result)
        try:
            self._objects.put(protocol.VisionObjects.from_result(result, frame.frame_id, scene).encode())
        except zenoh.ZError:  # the node is closing while this frame was processed
            if not self.stopping.is_set():
                raise
            return
        with self._lock:
            collection = self._collection
        if collection is not None and not collection.done.is_set():
            self._advance(collection, result, scene)

    def _advance(self, collection: Collection, result: FrameResult, scene: protocol.SceneDecision) -> None:
        """One processed frame of a collection: the named track's views, else those of the scene's
        focus (none while the scene is ambiguous: collecting the largest would teach a guess)."""
        tracked = [o for o in result.objects if o.track_id is not None]
        wanted = collection.track_id if collection.track_id is not None else scene.focus
        present = any(o.track_id == wanted for o in tracked) if wanted is not None else False
        config = self.collect_config
        collection.absent = 0 if present else collection.absent + 1
        ambiguous = collection.track_id is None and scene.ambiguous
        collection.ambiguous = collection.ambiguous + 1 if ambiguous else 0
        if collection.absent >= config.absent_frames and not collection.ambiguous:
            if collection.views:
                self._finish(collection, "lost")
                return
            if not collection.wait_for_object:
                self._finish(collection, "no_object")
                return
        if collection.ambiguous >= config.ambiguous_frames and not collection.views:
            self._finish(collection, "ambiguous")
            return
        view = result.view
        if view is None or not view.accepted or (wanted is not None and view.track_id != wanted):
            return
        if collection.track_id is None:
            collection.track_id = view.track_id  # stay with the object the views started on
        collection.views.append(view)
        if collection.extraction is not None:
            collection.extraction.add(FeatureInput.from_view(view))
        self._publish_progress(collection, result.stamp)
        if len(collection.views) >= collection.needed:
            self._finish(collection, "complete")

    @staticmethod
    def _finish(collection: Collection, status: str) -> None:
        collection.status = status
        collection.done.set()

    # --- collection -----------------------------------------------------------------------------

    def _on_collect(self, payload: Payload) -> protocol.CollectReply:
        request = protocol.CollectRequest.parse(payload)
        collection = Collection(
            request.request_id,
            request.count,
            None if request.track_id is None else int(request.track_id),
            preview=request.preview,
            wait_for_object=request.wait_for_object,
        )
        collection.extraction = BackgroundExtraction(self.extractor, self._extract_pool)
        if collection.track_id is not None and collection.track_id not in self._seen_tracks:
            # a track vision does not follow now never comes back under its id: say so at once
            return self._reply(collection, "no_object")
        with self._lock:
            if self._collection is not None and not self._collection.done.is_set():
                self._finish(self._collection, "failed")  # a newer request supersedes it
            self._collection = collection
            self._publish_progress(collection, None)  # "collected": 0, before any frame can add a view
        finished = collection.done.wait(request.timeout_s)
        status = collection.status if finished else "timeout"
        with self._lock:
            if self._collection is collection:
                self._collection = None
        return self._reply(collection, status or "timeout")

    def _publish_progress(self, collection: Collection, frame_stamp: float | None) -> None:
        """``frame_stamp``: the frame the newest view came from (a replay matches it to the recording)."""
        progress = protocol.CollectProgress(
            collection.request_id, len(collection.views), collection.needed, time.time(), frame_stamp
        )
        self._progress.put(progress.encode())

    def _reply(self, collection: Collection, status: str) -> protocol.CollectReply:
        views = collection.views[: collection.needed]
        return protocol.CollectReply(
            request_id=collection.request_id,
            status=status,
            track_id=None if collection.track_id is None else str(collection.track_id),
            views=len(views),
            backbone=self.backbone,
            features=self._collected_features(collection, views) if views else None,
            preview=preview_png(views) if collection.preview and views else None,
        )

    def features(self, views: list[View]) -> npt.NDArray[np.float32]:
        return self.extractor([FeatureInput.from_view(v) for v in views])

    def _collected_features(self, collection: Collection, views: list[View]) -> npt.NDArray[np.float32]:
        """Mostly extracted already, while the views arrived (vision.streaming)."""
        if collection.extraction is None:
            return self.features(views)
        return collection.extraction.features(len(views))

    def _on_cancel(self, payload: Payload) -> None:
        request = protocol.CollectCancel.parse(payload)
        with self._lock:
            collection = self._collection
        if collection is not None and collection.request_id == request.request_id:
            self._finish(collection, "failed")


def preview_png(views: list[View], count: int = 8, side: int = 64) -> str:
    """Up to ``count`` of the colour crops side by side, as base64 PNG (for summaries, not for learning)."""
    picked = [views[i] for i in np.linspace(0, len(views) - 1, min(count, len(views))).astype(int)]
    strip = Image.new("RGB", (side * len(picked), side))
    for i, view in enumerate(picked):
        strip.paste(Image.fromarray(view.color).resize((side, side)), (i * side, 0))
    out = io.BytesIO()
    strip.save(out, format="PNG")
    return base64.b64encode(out.getvalue()).decode()


class SceneJudge:
    """The scene decision of each processed frame, made once and published on ``vision/objects``.

    The tracker decides the focus (the moved object, else the previous focus, else the largest); this
    publishes which tracks the user can mean and turns the tracker's guess among still objects into
    "ambiguous". A track counts once it has been in view ``settle_frames`` processed frames (the
    tracker's ``confirm_frames``: younger, it may still be the hand), or while nothing settled is."""

    def __init__(self, settle_frames: int) -> None:
        self.settle_frames = settle_frames
        self._ages: dict[int, int] = {}

    def decide(self, result: FrameResult) -> protocol.SceneDecision:
        visible = in_view(result)
        self._ages = {
            o.track_id: self._ages.get(o.track_id, 0) + 1 for o in visible if o.track_id is not None
        }
        settled = [o for o in visible if self._ages.get(o.track_id or 0, 0) >= self.settle_frames] or visible
        candidates = tuple(o.track_id for o in settled if o.track_id is not None)
        moving = tuple(o.track_id for o in settled if o.moving and o.track_id is not None)
        if len(candidates) == 1:
            focus: int | None = candidates[0]
        else:
            focus = result.focus_id if result.focus_id in moving else None
        return protocol.SceneDecision(candidates, focus, moving)


def in_view(result: FrameResult) -> list[ObjectReport]:
    """The tracked objects the user can mean: not lost, with points."""
    return [o for o in result.objects if o.track_id is not None and o.status != "lost" and o.point_count]
