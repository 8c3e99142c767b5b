"""The robot's session as Rerun entities, logged from the typed messages of bridge.protocol.

No Zenoh here: ``SceneLogger`` is fed parsed messages (by bridge.view.node, or a test) and logs
them on two timelines, ``camera`` (the stamp of the newest frame drawn, so a replay is scrubbable
on its recorded time) and ``turn`` (the user's utterances so far). Frames, boxes and points are
logged at most ``max_hz`` times per second of camera time: the camera runs at 15-30 Hz and the
view must not take the CPU that vision needs.

Entities (docs/VIEW.md): ``world/camera`` (pinhole) with ``color``, ``depth``, ``objects`` (2-D
boxes: track id, moving, focus) and ``learning`` (the mask of the object whose views are being
collected); ``world/segments`` (3-D points coloured by track id), ``world/plane`` (the support
plane's points), ``world/objects`` (centroids); ``views/latest``, ``views/collected``,
``views/count``; ``recognition/answer``, ``recognition/score``, ``recognition/threshold``,
``recognition/scores/<label>``; ``dialogue/transcript``, ``dialogue/state``; ``memory/labels``,
``memory/nodes/<label>``, ``memory/showings/<label>``.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import rerun as rr
import rerun.blueprint as rrb

from bridge import protocol
from bridge.protocol import (
    CollectProgress,
    DialogueState,
    LabelsReply,
    ProtocolError,
    Recognized,
    RecognizeReply,
    SeenObject,
    SpeechIn,
    SpeechOut,
    VisionObjects,
)
from bridge.view.options import DEFAULT_RATE_HZ
from vision.frame import FrameDecodeError, RGBDFrame, decode_header

CAMERA_TIMELINE = "camera"
TURN_TIMELINE = "turn"
VISION_QUIET_S = 2.0  # no vision report for this long: frames are drawn on their own
GREY = (150, 150, 150)
# Distinct colours for track ids (track id modulo the palette); untracked candidates are grey.
PALETTE = (
    (230, 25, 75),
    (60, 180, 75),
    (255, 225, 25),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 240, 240),
    (240, 50, 230),
    (210, 245, 60),
    (250, 190, 212),
    (0, 128, 128),
    (170, 110, 40),
)


@dataclass(frozen=True)
class ViewConfig:
    """How much the view draws: a bounded rate and a sampled point cloud keep it cheap."""

    max_hz: float = DEFAULT_RATE_HZ  # frames (images, boxes, points) drawn per second of camera time, at most
    depth_hz: float = 1.0  # depth images drawn per second, at most (raw 16-bit: 600 KB at 640x480)
    grid_columns: int = 160  # 3-D points: the depth image sampled on about this many columns
    plane_tolerance_m: float = 0.01  # a point this close to the support plane is drawn as the plane
    history: int = 15  # recent frames and vision reports kept to cut out collected views (1 s at 15 Hz)
    jpeg_quality: int = 80


def track_color(track_id: int | None) -> tuple[int, int, int]:
    return GREY if track_id is None else PALETTE[track_id % len(PALETTE)]


def entity_part(label: str) -> str:
    """A label as one entity-path part ("laundry detergent" has a space)."""
    return str(rr.escape_entity_path_part(label))


def blueprint() -> rrb.Blueprint:
    """The default layout: camera, depth and the 3-D scene left; dialogue, views, recognition and
    memory right; the camera timeline selected (scrub a replay on its recorded time)."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Horizontal(
                    rrb.Spatial2DView(
                        origin="world/camera", contents=["+ $origin/**", "- $origin/depth"], name="camera"
                    ),
                    rrb.Spatial2DView(origin="world/camera", contents=["+ $origin/depth"], name="depth"),
                    column_shares=[2, 1],
                ),
                rrb.Spatial3DView(
                    origin="world", contents=["+ $origin/**", "- /world/camera/depth"], name="3-D scene"
                ),
            ),
            rrb.Vertical(
                rrb.TextLogView(origin="dialogue", name="dialogue"),
                rrb.Horizontal(
                    rrb.Spatial2DView(origin="views/latest", name="latest view"),
                    rrb.TextDocumentView(origin="views/count", name="views"),
                ),
                rrb.TextDocumentView(origin="recognition/answer", name="recognition"),
                rrb.TimeSeriesView(origin="recognition", name="open-set score vs threshold"),
                rrb.TextDocumentView(origin="memory/labels", name="memory"),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=CAMERA_TIMELINE),
        collapse_panels=True,
    )


class SceneLogger:
    """Logs what the robot sees, says and knows into one Rerun recording stream (thread-safe)."""

    def __init__(self, stream: rr.RecordingStream, config: ViewConfig | None = None) -> None:
        self.stream = stream
        self.config = config or ViewConfig()
        self.frames_drawn = 0
        self._lock = threading.Condition()  # notified by each frame, for ``finish``
        self._frames: deque[tuple[float, bytes]] = deque(maxlen=self.config.history)
        self._reports: deque[VisionObjects] = deque(maxlen=self.config.history)
        self._camera_stamp = 0.0
        self._turn = 0
        self._drawn_at = -math.inf  # camera stamp of the last frame drawn
        self._depth_at = -math.inf  # and of the last depth image
        self._bare: float | None = None  # stamp of a frame drawn without vision's report
        # Due reports whose frames have not come yet, oldest first: the frames' subscriber runs on its own
        # thread and, on a loaded machine, may lag behind vision by several reports.
        self._early: deque[VisionObjects] = deque(maxlen=self.config.history)
        self._report_seen = time.monotonic()  # of the last vision report (or the start: vision may come)
        self._pinhole: tuple[float, ...] | None = None
        self._collecting = False
        stream.log("world", rr.ViewCoordinates.RDF, static=True)
        stream.send_blueprint(blueprint())

    # --- camera and vision ---------------------------------------------------------------------

    def frame(self, payload: bytes) -> None:
        """A ``camera/rgbd`` payload: kept for the vision report of the same stamp, drawn on its own
        only while no vision node reports (a camera-only session)."""
        stamp = _frame_stamp(payload)
        with self._lock:
            self._frames.append((stamp, payload))
            self._draw_early_alone(stamp)
            if self._early and self._early[0].stamp == stamp:
                frame = protocol.parse_frame(payload)
                self._draw_frame(frame)
                self._draw_objects(self._early.popleft(), frame)
            elif time.monotonic() - self._report_seen > VISION_QUIET_S and self._due(stamp):
                self._draw_frame(protocol.parse_frame(payload))
                self._bare = stamp
            self._lock.notify_all()  # reports may have stopped waiting (``finish``)

    def objects(self, report: VisionObjects) -> None:
        with self._lock:
            self._reports.append(report)
            self._report_seen = time.monotonic()
            if report.stamp == self._bare:  # its frame was drawn alone: vision is back, draw its objects
                self._draw_objects(report, self._frame_at(report.stamp))
            elif self._due(report.stamp):
                frame = self._frame_at(report.stamp)
                if frame is None:  # the frame's subscriber lags behind vision's (its own thread): wait
                    self._early.append(report)
                else:
                    self._draw_frame(frame)
                    self._draw_objects(report, frame)
            self._bare = None

    def finish(self, timeout: float) -> None:
        """The view is closing: reports still waiting for their frames get ``timeout`` seconds for them
        to come (the camera's subscription is still open), then are drawn without them, so that every
        report received is in the saved recording (a replay closes right after its last frame)."""
        with self._lock:
            self._lock.wait_for(lambda: not self._early, timeout)
            while self._early:
                self._draw_objects(self._early.popleft(), None)

    def _draw_early_alone(self, stamp: float) -> None:
        """The reports whose frames will not come, drawn without them. Frames come in order, so the
        frame stamped ``stamp`` says that those queued before its own report (a new replay's stamps go
        back), or stamped before it, lost theirs."""
        waited_for = any(r.stamp == stamp for r in self._early)
        while self._early and self._early[0].stamp != stamp and (waited_for or self._early[0].stamp < stamp):
            self._draw_objects(self._early.popleft(), None)

    def _due(self, stamp: float) -> bool:
        """At most ``max_hz`` frames per second of camera time; a stamp going back (a new replay) is due."""
        if 0.0 <= stamp - self._drawn_at < 1.0 / self.config.max_hz:
            return False
        self._drawn_at = stamp
        return True

    def _frame_at(self, stamp: float) -> RGBDFrame | None:
        payload = next((p for s, p in reversed(self._frames) if s == stamp), None)
        return None if payload is None else protocol.parse_frame(payload)

    def _draw_frame(self, frame: RGBDFrame) -> None:
        self._camera_stamp = frame.stamp
        self._at()
        k = frame.intrinsics
        pinhole = (k.fx, k.fy, k.cx, k.cy, k.width, k.height)
        if pinhole != self._pinhole:
            self.stream.log(
                "world/camera",
                rr.Pinhole(
                    focal_length=[k.fx, k.fy],
                    principal_point=[k.cx, k.cy],
                    width=k.width,
                    height=k.height,
                    camera_xyz=rr.ViewCoordinates.RDF,
                ),
                static=True,
            )
            self._pinhole = pinhole
        self.stream.log("world/camera/color", rr.Image(frame.color).compress(self.config.jpeg_quality))
        if not 0.0 <= frame.stamp - self._depth_at < 1.0 / self.config.depth_hz:
            depth_mm = np.nan_to_num(frame.depth * 1000.0, nan=0.0).clip(0, 65535).astype(np.uint16)
            self.stream.log("world/camera/depth", rr.DepthImage(depth_mm, meter=1000.0))
            self._depth_at = frame.stamp
        self.frames_drawn += 1

    def _draw_objects(self, report: VisionObjects, frame: RGBDFrame | None) -> None:
        self._camera_stamp = report.stamp
        self._at()
        objects = report.objects
        self.stream.log(
            "world/camera/objects",
            rr.Boxes2D(
                mins=[o.bbox[:2] for o in objects],
                sizes=[(o.bbox[2] - o.bbox[0], o.bbox[3] - o.bbox[1]) for o in objects],
                labels=[_box_label(o, report.focus) for o in objects],
                colors=[track_color(o.track_id) for o in objects],
                radii=[2.0 if _is_focus(o, report.focus) else 0.5 for o in objects],
            ),
        )
        centroids = [o for o in objects if o.track_id is not None]
        self.stream.log(
            "world/objects",
            rr.Points3D(
                [o.centroid for o in centroids],
                labels=[_box_label(o, report.focus) for o in centroids],
                colors=[track_color(o.track_id) for o in centroids],
                radii=0.01,
            ),
        )
        if frame is not None:
            self._draw_points(report, frame)
        self._draw_learning_mask(report)

    def _draw_points(self, report: VisionObjects, frame: RGBDFrame) -> None:
        step = max(1, frame.intrinsics.width // self.config.grid_columns)
        points = frame.points()[::step, ::step]
        valid = np.isfinite(points[..., 2])
        colors = np.zeros(points.shape, dtype=np.uint8)
        segmented = np.zeros(valid.shape, dtype=bool)
        for o in report.objects:
            if o.mask is None or o.mask.size != frame.shape:
                continue
            mask = o.mask.to_array()[::step, ::step] & valid
            colors[mask] = track_color(o.track_id)
            segmented |= mask
        self.stream.log(
            "world/segments", rr.Points3D(points[segmented], colors=colors[segmented], radii=0.003)
        )
        plane = np.zeros(valid.shape, dtype=bool)
        if report.plane is not None:
            plane = _near_plane(points, report.plane.coefficients, self.config.plane_tolerance_m)
            plane &= valid & ~segmented
        plane[1::2, :] = plane[:, 1::2] = False  # the table on half the grid: a quarter of its points
        self.stream.log("world/plane", rr.Points3D(points[plane], colors=GREY, radii=0.004))

    def _draw_learning_mask(self, report: VisionObjects) -> None:
        focus = next((o for o in report.objects if _is_focus(o, report.focus)), None)
        if not self._collecting or focus is None or focus.mask is None:
            self.stream.log("world/camera/learning", rr.Clear(recursive=False))
            return
        class_id = 1 + (focus.track_id or 0) % len(PALETTE)
        image = focus.mask.to_array().astype(np.uint8) * np.uint8(class_id)
        self.stream.log("world/camera/learning", rr.SegmentationImage(image, opacity=0.5))

    # --- views being collected -----------------------------------------------------------------

    def progress(self, message: CollectProgress) -> None:
        with self._lock:
            self._collecting = message.collected < message.needed
            if message.frame_stamp is not None:
                self._camera_stamp = max(self._camera_stamp, message.frame_stamp)
            self._at()
            self.stream.log("views/collected", rr.Scalars(message.collected))
            self.stream.log(
                "views/count",
                rr.TextDocument(f"{message.collected}/{message.needed} views (request {message.request_id})"),
            )
            crop = None if message.frame_stamp is None else self._view_crop(message.frame_stamp)
            if crop is not None:
                self.stream.log("views/latest", rr.Image(crop))

    def _view_crop(self, stamp: float) -> npt.NDArray[np.uint8] | None:
        """The colour crop of the focus object in the frame a view came from (background blacked out)."""
        report = next((r for r in reversed(self._reports) if r.stamp == stamp), None)
        frame = self._frame_at(stamp)
        if report is None or frame is None:
            return None
        focus = next((o for o in report.objects if _is_focus(o, report.focus)), None)
        if focus is None:
            return None
        x0, y0, x1, y1 = focus.bbox
        crop = frame.color[y0:y1, x0:x1].copy()
        if focus.mask is not None and focus.mask.size == frame.shape:
            crop[~focus.mask.to_array()[y0:y1, x0:x1]] = 0
        return crop if crop.size else None

    # --- dialogue ------------------------------------------------------------------------------

    def heard(self, message: SpeechIn) -> None:
        with self._lock:
            self._turn += 1
            self._at()
            source = "" if message.source == "typed" else f" (heard, {message.confidence or 0.0:.2f})"
            self.stream.log("dialogue/transcript", rr.TextLog(f"user: {message.text}{source}", level="USER"))

    def said(self, message: SpeechOut) -> None:
        with self._lock:
            self._at()
            self.stream.log("dialogue/transcript", rr.TextLog(f"robot: {message.text}", level="ROBOT"))

    def state(self, message: DialogueState) -> None:
        with self._lock:
            self._at()
            text = f"{message.previous} -> {message.state} ({message.trigger})"
            if message.label:
                text += f" label {message.label!r}"
            if message.total:
                text += f" views {message.collected}/{message.total}"
            details = ", ".join(f"{k}={v}" for k, v in message.details)
            self.stream.log(
                "dialogue/state", rr.TextLog(text + (f"; {details}" if details else ""), level="STATE")
            )

    # --- memory --------------------------------------------------------------------------------

    def recognized(self, message: Recognized) -> None:
        """A recognition: the answer, the ranking, and the open-set score against the threshold."""
        answer, threshold = message.answer, message.threshold
        with self._lock:
            self._at()
            self.stream.log(
                "recognition/answer",
                rr.TextDocument(_answer_text(answer, threshold), media_type="text/markdown"),
            )
            if answer.ranking:
                self.stream.log("recognition/score", rr.Scalars(answer.ranking[0].score))
            if threshold is not None and math.isfinite(threshold):
                self.stream.log("recognition/threshold", rr.Scalars(threshold))
            for candidate in answer.ranking:
                self.stream.log(
                    f"recognition/scores/{entity_part(candidate.label)}", rr.Scalars(candidate.score)
                )

    def labels(self, reply: LabelsReply) -> None:
        """What the memory knows: per label, its GWR nodes and the showings it was learned from."""
        with self._lock:
            self._at()
            rows = ["| label | GWR nodes | showings | views |", "|---|---|---|---|"]
            for info in reply.labels:
                rows.append(f"| {info.label} | {info.nodes} | {info.showings} | {info.views} |")
                part = entity_part(info.label)
                self.stream.log(f"memory/nodes/{part}", rr.Scalars(info.nodes))
                self.stream.log(f"memory/showings/{part}", rr.Scalars(info.showings))
            self.stream.log("memory/labels", rr.TextDocument("\n".join(rows), media_type="text/markdown"))

    def _at(self) -> None:
        """Both timelines for what is logged next (Rerun's time is per thread)."""
        self.stream.set_time(CAMERA_TIMELINE, timestamp=self._camera_stamp)
        self.stream.set_time(TURN_TIMELINE, sequence=self._turn)


def _frame_stamp(payload: bytes) -> float:
    protocol.check_size(protocol.CAMERA_RGBD, payload)
    try:
        return float(decode_header(payload)["stamp"])
    except (FrameDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ProtocolError("malformed", f"{protocol.CAMERA_RGBD}: {exc}") from None


def _is_focus(o: SeenObject, focus: int | None) -> bool:
    return focus is not None and o.track_id == focus


def _box_label(o: SeenObject, focus: int | None) -> str:
    parts = ["untracked" if o.track_id is None else f"#{o.track_id}"]
    if o.moving:
        parts.append("moving")
    if _is_focus(o, focus):
        parts.append("FOCUS")
    if o.status not in ("tracking", "untracked"):
        parts.append(o.status)
    return " ".join(parts)


def _near_plane(
    points: npt.NDArray[np.float32], coefficients: tuple[float, float, float, float], tolerance: float
) -> npt.NDArray[np.bool_]:
    a, b, c, d = coefficients
    norm = math.sqrt(a * a + b * b + c * c) or 1.0
    with np.errstate(invalid="ignore"):
        distance = np.abs(points @ np.array([a, b, c], dtype=np.float32) + d) / norm
        return np.asarray(distance < tolerance)


def _answer_text(answer: RecognizeReply, threshold: float | None) -> str:
    said = answer.label if answer.known and answer.label else "unknown"
    lines = [f"**{said}** (nearest: {answer.best or '-'}, confidence {answer.confidence:.2f})", ""]
    if threshold is not None:
        lines += [f"known when the open-set score is at most **{threshold:.2f}**", ""]
    lines += ["| rank | label | score | distance |", "|---|---|---|---|"]
    lines += [
        f"| {i} | {c.label} | {c.score:.3f} | {c.distance:.3f} |" for i, c in enumerate(answer.ranking, 1)
    ]
    return "\n".join(lines)
