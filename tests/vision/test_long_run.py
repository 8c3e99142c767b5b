"""A camera left running on a looped showing must not degrade (issue 17, F12).

The camera node loops a synthetic showing (the hand reaches in, lifts the mug, puts it down 8 cm from
where it stood, leaves) for as long as the service runs, so at every loop start the mug jumps back.
Two faults turned that into two tracked objects in front of one mug, for good:

* the last piece of the leaving arm started a track each loop (fixed by the hand memory; the first
  test, through the whole pipeline);
* after the jump the filter, too far off for the ICP, stayed matched to the mug's cluster without
  ever explaining it, so it never re-anchored and drifted; at a later jump a new track started on the
  mug and the old one, matched to nothing, followed the mug's points with the ICP and stayed
  "visible" for ever. Which loop it happens in depends on the tracker's random draws and on the frames
  a slow consumer drops: in ``serve`` after 6-15 minutes. (And once the jump re-anchored the track,
  the jump must not become its velocity: with the segmentation of 932fbcd, which splits the still mug
  in frames 3-5, the prediction thrown 4.5 cm past the mug started a track on the other half.)
  The second test drives the tracker alone
  (the segmentation of the 30 frames computed once: it is deterministic) with a seeded 30 % of the
  frames dropped, which reproduced it in the 6th loop; the third puts a second track on a tracked
  object directly (however it got there, one of them must go).
"""

from __future__ import annotations

import numpy as np
import pytest

from vision.frame import RGBDFrame, decode_frame, encode_frame
from vision.pipeline import VisionPipeline
from vision.segment import SegmentResult, SegmentStatus, segment
from vision.track import ParticleTracker, TrackState, TrackStatus

LOOPS = 4
DROPPED_LOOPS = 40  # the drop pattern below gave two tracks from loop 6 on before the fix
DROP_SHARE, DROP_SEED = 0.3, 1  # serve processed 10.6 of 15 frames/s in the 30-minute soak


def _mug_frames() -> list[RGBDFrame]:
    try:
        from vision.sources import open_source

        with open_source("synthetic:mug") as source:
            return list(source.frames())
    except (ImportError, OSError, ValueError) as exc:  # the renderer's assets are missing
        pytest.skip(f"synthetic:mug cannot be rendered: {exc}")


def _in_view(states: list[TrackState]) -> list[int]:
    return [s.track_id for s in states if s.status is not TrackStatus.LOST and len(s.points)]


@pytest.fixture(scope="module")
def mug_segments() -> list[SegmentResult]:
    """The looped showing's frames as vision receives them (the wire's 16-bit millimetre depth), segmented."""
    config = VisionPipeline().config.segment
    frames = [
        decode_frame(encode_frame(RGBDFrame(f.color, f.depth, f.intrinsics, f.stamp))) for f in _mug_frames()
    ]
    return [segment(f, config) for f in frames]


@pytest.mark.slow
def test_looped_showing_keeps_one_track() -> None:
    frames = _mug_frames()
    pipeline = VisionPipeline()
    several, ids = [], set()
    for loop in range(LOOPS):
        for i, f in enumerate(frames):
            frame = RGBDFrame(f.color, f.depth, f.intrinsics, (loop * len(frames) + i) / 15.0, f.frame_id)
            tracked = [o.track_id for o in pipeline.process(frame).objects if o.track_id is not None]
            ids |= set(tracked)
            if len(tracked) > 1:
                several.append((loop, i, tracked))
        alive = pipeline.tracker.track_ids
        assert len(alive) <= 1, f"tracks alive after loop {loop}: {alive}"
    assert not several, f"frames with several tracked objects (loop, frame, ids): {several[:10]}"
    assert len(ids) <= 2, f"track ids over {LOOPS} loops: {sorted(ids)}"  # the mug, or it and one re-start


@pytest.mark.parametrize("start", [9, 10])
def test_a_vision_started_mid_showing_keeps_no_view_of_a_track_it_drops(start: int) -> None:
    """A vision process restarted while the hand is about to reach the mug (the kill test: the camera
    plays on) first sees the mug as a new track, which the hand's arrival within ``confirm_frames``
    drops as the hand's fingertips. Views of it, taken by a collection, left it waiting for a track
    that never came back ("I lost sight of the mug"): no view of a track is accepted before the
    tracker has confirmed it."""
    frames = _mug_frames()
    pipeline = VisionPipeline()
    accepted: dict[int, int] = {}
    for i in range(start, start + 2 * len(frames)):
        view = pipeline.process(frames[i % len(frames)]).view
        if view is not None and view.accepted:
            accepted[view.track_id] = accepted.get(view.track_id, 0) + 1
    dropped = set(accepted) - set(pipeline.tracker.track_ids)
    assert not dropped, f"views accepted of tracks dropped since: {accepted}"
    assert sum(accepted.values()) >= len(frames)  # the mug's views are still taken


@pytest.mark.slow
def test_looped_showing_with_dropped_frames_keeps_one_track(mug_segments: list[SegmentResult]) -> None:
    tracker = ParticleTracker(VisionPipeline().config.tracker)
    drops = np.random.default_rng(DROP_SEED)
    several, ids, processed = [], set(), 0
    for loop in range(DROPPED_LOOPS):
        for i, seg in enumerate(mug_segments):
            if drops.random() < DROP_SHARE:
                continue
            assert seg.status in (SegmentStatus.OK, SegmentStatus.NO_OBJECTS)
            tracked = _in_view(tracker.step(seg))
            processed += 1
            ids |= set(tracked)
            if len(tracked) > 1:
                several.append((loop, i, tracked))
    assert processed > 0.6 * DROPPED_LOOPS * len(mug_segments)
    assert not several, (
        f"{len(several)} of {processed} frames with two tracks (loop, frame, ids): {several[:5]}"
    )
    assert len(ids) <= 2, f"track ids over {DROPPED_LOOPS} loops: {sorted(ids)}"


@pytest.mark.slow
def test_a_second_track_on_a_tracked_object_is_dropped(mug_segments: list[SegmentResult]) -> None:
    """Two tracks on one still mug (the state the soak ended in): the one matched to nothing goes."""
    still = mug_segments[0]  # the mug alone on the table, before the hand comes
    tracker = ParticleTracker(VisionPipeline().config.tracker)
    for _ in range(12):  # an established track: older than the motion window
        assert _in_view(tracker.step(still)) == [1]
    up = np.asarray(still.plane.coefficients[:3], np.float32) if still.plane is not None else None
    assert up is not None
    tracker._start(still.candidates[0], up, 0)  # a second track on the same cluster
    assert tracker.track_ids == [1, 2]
    seen = [_in_view(tracker.step(still)) for _ in range(10)]
    assert all(len(tracked) <= 1 for tracked in seen[1:]), seen
    assert len(tracker.track_ids) == 1
