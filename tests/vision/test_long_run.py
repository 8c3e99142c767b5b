"""A camera left running on a looped showing must not degrade (issue 17, F12).

The camera node loops a synthetic showing (the hand reaches in, lifts the mug, puts it down, leaves)
for as long as the service runs. Before the fix, the last piece of the leaving arm started a track
each loop that lived on into the next loop's first frames: every loop had frames with two tracked
objects, and "what is this?" answered "I can see several objects". A simulated clock (stamps at
15 Hz) replays the same frames loop after loop.
"""

from __future__ import annotations

import pytest

from vision.frame import RGBDFrame
from vision.pipeline import VisionPipeline

LOOPS = 4


@pytest.mark.slow
def test_looped_showing_keeps_one_track() -> None:
    try:
        from vision.sources import open_source

        with open_source("synthetic:mug") as source:
            frames = list(source.frames())
    except (ImportError, OSError, ValueError) as exc:  # the renderer's assets are missing
        pytest.skip(f"synthetic:mug cannot be rendered: {exc}")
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
