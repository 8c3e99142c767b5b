"""The per-frame vision pipeline: segment → track → mask → view of the object of interest.

``VisionPipeline(config).process(frame)`` returns a :class:`FrameResult` that says what it saw (every
object with its track id, pixel bbox, 3-D centroid, point count, flags, mask and whether it is being
moved), which object is the focus (the one the user moves, or the only one) and, for that object, a
:class:`~vision.preprocess.View` with its acceptance verdict. Bad input never raises: the result's
status says what was wrong. A result goes out as the bus's ``vision/objects`` message
(``bridge.protocol.VisionObjects.from_result``), the one serialisation of it; the CLI prints the same.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from vision.frame import RGBDFrame
from vision.preprocess import PreprocessConfig, View, ViewGate, make_view, mask_from_points
from vision.segment import (
    Candidate,
    Flag,
    Plane,
    SegmentConfig,
    SegmentResult,
    SegmentStatus,
    StageTimer,
    segment,
)
from vision.track import ParticleTracker, TrackerConfig, TrackState, TrackStatus, supported

log = logging.getLogger(__name__)
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class PipelineConfig:
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    views: bool = True  # build the 224x224 view of the focus object


@dataclass
class ObjectReport:
    """One object (tracked or merely segmented) in one frame."""

    track_id: int | None  # None: segmented but not tracked (too small, a hand alone, ...)
    status: str  # a TrackStatus value, or "untracked"
    bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 pixels (exclusive end)
    centroid: tuple[float, float, float]  # metres, camera frame
    point_count: int  # mask pixels with depth
    flags: list[str]
    mask: BoolArray = field(repr=False)
    moving: bool = False  # a track being moved or just held up (TrackState.moving); never an untracked one


@dataclass
class FrameResult:
    stamp: float
    status: SegmentStatus
    message: str
    plane: Plane | None
    objects: list[ObjectReport]
    focus_id: int | None
    view: View | None
    notes: list[str] = field(default_factory=list)
    timings_ms: dict[str, float] = field(default_factory=dict)  # wall clock per stage
    cpu_ms: dict[str, float] = field(default_factory=dict)  # CPU time per stage
    counts: dict[str, int] = field(default_factory=dict)  # points entering each stage
    # Hand and arm pieces (reaching in from beyond the table, held beside an object, or right next to
    # such a piece): seen, never objects, so a single held mug is one object (issue 13).
    hands: list[ObjectReport] = field(default_factory=list)

    @property
    def focus(self) -> ObjectReport | None:
        return next((o for o in self.objects if o.track_id is not None and o.track_id == self.focus_id), None)


class VisionPipeline:
    """Stateful across frames (tracks, view stability); one instance per camera stream."""

    def __init__(self, config: PipelineConfig | None = None) -> None:
        self.config = config or PipelineConfig()
        self.tracker = ParticleTracker(self.config.tracker)
        self.gate = ViewGate(self.config.preprocess)

    def reset(self) -> None:
        """Forget all tracks (a new showing, a new scene)."""
        self.tracker.reset()
        self.gate.reset()

    def process(self, frame: RGBDFrame) -> FrameResult:
        try:
            return self._process(frame)
        except Exception as exc:  # the dialogue must get an answer, never a traceback
            log.exception("vision pipeline failed")
            return FrameResult(
                frame.stamp, SegmentStatus.ERROR, f"{type(exc).__name__}: {exc}", None, [], None, None
            )

    def _process(self, frame: RGBDFrame) -> FrameResult:
        seg = segment(frame, self.config.segment)
        timer = StageTimer()
        states = self.tracker.step(seg) if seg.status in (SegmentStatus.OK, SegmentStatus.NO_OBJECTS) else []
        timer.lap("track")
        reports = self._objects(frame, seg.candidates, states, seg.plane)
        objects, hands = _split_hands(reports, seg, self.config.tracker.support_gap)
        timer.lap("mask")
        focus_id = self.tracker.focus_id
        view = self._view(frame, objects, states, focus_id)
        timer.lap("view")
        timings = {**seg.timings_ms, **timer.laps}
        timings["total"] = sum(timings.values())
        cpu = {**seg.cpu_ms, **timer.cpu_laps}
        cpu["total"] = sum(cpu.values())
        counts = {**seg.counts, "track": len(seg.above), "mask": sum(o.point_count for o in objects)}
        counts["view"] = view.box[2] ** 2 if view is not None else 0
        return FrameResult(
            frame.stamp,
            seg.status,
            seg.message,
            seg.plane,
            objects,
            focus_id,
            view,
            seg.notes,
            timings,
            cpu,
            counts,
            hands,
        )

    def _objects(
        self,
        frame: RGBDFrame,
        candidates: list[Candidate],
        states: list[TrackState],
        plane: Plane | None,
    ) -> list[ObjectReport]:
        reports = []
        used = set()
        for state in states:
            cand = candidates[state.candidate] if state.candidate is not None else None
            if cand is not None and state.clean:
                mask = cand.mask
            else:  # held by a hand, occluded or cut: back-project the tracked shape
                coeffs = plane.coefficients if plane is not None else None
                mask = mask_from_points(frame, state.points, coeffs, self.config.preprocess, state.colors)
            # What the matched cluster has beyond the object (a hand holding it) is reported on its own.
            rest = cand.mask & ~mask if cand is not None and not state.clean else None
            attached = (
                rest is not None and int(np.count_nonzero(rest)) >= self.config.preprocess.min_mask_pixels
            )
            flags = self._flags(frame, cand, state, mask, attached)
            box = cand.bbox if cand is not None and mask is cand.mask else None
            reports.append(
                self._report(
                    state.track_id, state.status.value, mask, state.position, flags, state.moving, box
                )
            )
            if cand is None:
                continue
            used.add(state.candidate)
            if attached and rest is not None:
                hand = set(cand.flags) | {Flag.ATTACHED}
                reports.append(self._report(None, "untracked", rest, cand.centroid, hand))
        for i, cand in enumerate(candidates):
            if i not in used:
                report = self._report(
                    None, "untracked", cand.mask, cand.centroid, set(cand.flags), bbox=cand.bbox
                )
                reports.append(report)
        return reports

    def _flags(
        self, frame: RGBDFrame, cand: Candidate | None, state: TrackState, mask: BoolArray, attached: bool
    ) -> set[Flag]:
        """A clean cluster's flags are the object's; a merged one's describe the whole cluster: recompute."""
        if cand is not None and state.clean:
            return set(cand.flags)
        flags = {Flag.ATTACHED} if attached else set()
        if mask.any():
            x0, y0, x1, y1 = _bbox(mask)
            h, w = frame.shape
            b = self.config.segment.border_px
            if x0 <= b or y0 <= b or x1 >= w - b or y1 >= h - b:
                flags.add(Flag.TOUCHES_BORDER)
        return flags

    @staticmethod
    def _report(
        track_id: int | None,
        status: str,
        mask: BoolArray,
        centroid: tuple[float, float, float],
        flags: set[Flag],
        moving: bool = False,
        bbox: tuple[int, int, int, int] | None = None,
    ) -> ObjectReport:
        """``bbox``: the mask's bbox when known (a candidate's), which spares two passes over the frame."""
        if bbox is None:
            bbox = _bbox(mask) if mask.any() else (0, 0, 0, 0)
        return ObjectReport(
            track_id,
            status,
            bbox,
            centroid,
            int(np.count_nonzero(mask)),
            sorted(f.value for f in flags),
            mask,
            moving,
        )

    def _view(
        self,
        frame: RGBDFrame,
        objects: list[ObjectReport],
        states: list[TrackState],
        focus_id: int | None,
    ) -> View | None:
        if not self.config.views or focus_id is None:
            return None
        report = next((o for o in objects if o.track_id == focus_id), None)
        state = next((s for s in states if s.track_id == focus_id), None)
        if report is None or state is None or state.status is TrackStatus.LOST or not report.mask.any():
            return None
        partial = Flag.TOUCHES_BORDER.value in report.flags
        accepted, reason = self.gate.judge(focus_id, report.mask, state.visible, partial)
        if accepted and not state.confirmed:
            accepted, reason = False, "a new track: it may still be the hand reaching in"
        return make_view(frame, report.mask, focus_id, self.config.preprocess, accepted, reason)


def _split_hands(
    reports: list[ObjectReport], seg: SegmentResult, gap: float, margin: float = 0.05
) -> tuple[list[ObjectReport], list[ObjectReport]]:
    """(objects, hands): the untracked pieces the tracker counts as hand or arm are hands, not objects.

    That is a piece reaching in from beyond the table or cut by the image border (the tracker starts no
    track on either), the rest of a cluster a tracked object was held in (``attached``), a piece
    floating more than ``gap`` above the table and every other cluster, or one within ``margin`` of a
    reaching piece. Untracked pieces too small or too large to be an object are neither (noise).
    """
    reaching = {Flag.REACHES_OUTSIDE, Flag.TOUCHES_BORDER}
    arms = [c for c in seg.candidates if c.flags & reaching and len(c.points)]
    objects: list[ObjectReport] = []
    hands: list[ObjectReport] = []
    for report in reports:
        if report.track_id is not None:
            objects.append(report)
            continue
        flags = set(report.flags)
        if {Flag.TOO_SMALL.value, Flag.TOO_LARGE.value} & flags:
            continue
        cand = next((c for c in seg.candidates if c.mask is report.mask), None)
        hand = bool({f.value for f in reaching | {Flag.ATTACHED}} & flags)
        if cand is not None and not hand:
            hand = not supported(cand, seg, gap) or any(
                _near(cand.points, arm.points, margin) for arm in arms if arm is not cand
            )
        (hands if hand else objects).append(report)
    return objects, hands


def _near(points: npt.NDArray[np.float32], other: npt.NDArray[np.float32], margin: float) -> bool:
    """Whether some point lies within ``margin`` of some point of ``other``."""
    from scipy.spatial import cKDTree

    if not len(points):
        return False
    dist, _ = cKDTree(other).query(points, k=1, distance_upper_bound=margin)
    return bool(np.isfinite(dist).any())


def _bbox(mask: BoolArray) -> tuple[int, int, int, int]:
    rows, cols = np.any(mask, axis=1), np.any(mask, axis=0)
    y0, y1 = int(np.argmax(rows)), len(rows) - int(np.argmax(rows[::-1]))
    x0, x1 = int(np.argmax(cols)), len(cols) - int(np.argmax(cols[::-1]))
    return x0, y0, x1, y1
