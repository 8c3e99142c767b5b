"""End-to-end quality: the real PCL captures, the synthetic showings (mask IoU, identity), bad input, CLI."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from test_segment import FLOOR, TABLE, render_scene
from test_track import PUSHED_TO, pushed_by_a_hand

from bridge.protocol import VisionObjects
from vision.frame import CameraIntrinsics, RGBDFrame
from vision.pipeline import FrameResult, VisionPipeline
from vision.segment import SegmentStatus, segment

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "pcl"
MUG = DATA / "table_scene_mug_stereo_textured.pcd"
BOTTLES = DATA / "milk_cartoon_all_small_clorox.pcd"
# One showing per session (category, instance, session): a handful, to keep the test short.
SHOWINGS = [("mug", 1, 1), ("banana", 1, 2), ("mug", 2, 3), ("banana", 2, 4)]


def _real(path: Path) -> RGBDFrame:
    if not path.exists():
        pytest.skip(f"real PCD capture not found: {path} (../shared/data/pcl relative to the repo)")
    from vision.sources.pcd import read_pcd

    return read_pcd(path)


def _plane_share(frame: RGBDFrame, result, mask: np.ndarray) -> float:
    a, b, c, d = result.plane.coefficients
    height = frame.points()[mask] @ np.array([a, b, c], np.float32) + d
    return float(np.mean(np.abs(height) < 0.008))


def test_real_mug_on_the_table_is_one_object() -> None:
    frame = _real(MUG)
    result = segment(frame)
    assert result.status is SegmentStatus.OK
    objects = [c for c in result.candidates if c.usable]
    assert len(objects) == 1
    x0, y0, x1, y1 = objects[0].bbox
    # the mug (handle included) as a person reads it off the image
    assert abs(x0 - 330) < 15 and abs(x1 - 495) < 15 and abs(y0 - 233) < 15 and abs(y1 - 385) < 15
    assert not objects[0].flags
    for cand in result.candidates:
        assert _plane_share(frame, result, cand.mask) < 0.15


def test_real_bottles_on_the_floor_are_three_objects() -> None:
    frame = _real(BOTTLES)
    result = segment(frame)
    near = [c for c in result.candidates if c.usable and c.centroid[2] < 1.0]
    assert len(near) == 3  # detergent, milk carton, bleach; each one object
    centres = sorted((c.bbox[0] + c.bbox[2]) / 2 for c in near)
    assert centres == pytest.approx([143, 280, 450], abs=20)
    for cand in near:
        assert not cand.flags and cand.point_count > 5000
    for cand in result.candidates:
        assert _plane_share(frame, result, cand.mask) < 0.15


@pytest.fixture(scope="module")
def showings() -> list[tuple[tuple[str, int, int], list[RGBDFrame], list[FrameResult]]]:
    try:
        from vision.synthetic.showing import render_showing
    except ImportError as exc:
        pytest.skip(f"synthetic corpus unavailable: {exc}")
    out = []
    for category, instance, session in SHOWINGS:
        frames = render_showing(category, instance, session, n_frames=30, seed=0)
        pipeline = VisionPipeline()
        out.append(((category, instance, session), frames, [pipeline.process(f) for f in frames]))
    return out


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def test_synthetic_mask_iou(showings) -> None:
    ious, hand_ious = [], []
    for _, frames, results in showings:
        for frame, result in zip(frames, results, strict=False):
            focus = result.focus
            mask = focus.mask if focus is not None else np.zeros(frame.shape, bool)
            iou = _iou(mask, np.asarray(frame.metadata["mask"], bool))
            ious.append(iou)
            if frame.metadata["hand"]:
                hand_ious.append(iou)
    assert len(hand_ious) > 0.3 * len(ious)
    assert np.median(ious) >= 0.90
    assert np.median(hand_ious) >= 0.80  # held objects (docs/VISION.md gives the measured figure)


def test_synthetic_identity_is_kept_over_each_showing(showings) -> None:
    kept = 0
    for _, _, results in showings:
        first = results[0].focus_id
        kept += first is not None and all(
            r.focus_id == first and r.focus is not None and r.focus.status != "lost" for r in results
        )
    assert kept / len(showings) >= 0.95


def test_synthetic_views_are_accepted_when_stable(showings) -> None:
    for _, _, results in showings:
        views = [r.view for r in results if r.view is not None]
        assert len(views) == len(results)
        assert not views[0].accepted and "first view" in views[0].reason
        assert sum(v.accepted for v in views) >= 0.6 * len(views)


def test_the_report_says_which_object_is_being_moved() -> None:
    pipeline = VisionPipeline()
    results = [pipeline.process(render_scene([TABLE, FLOOR, *b], noise=0.001)) for b in pushed_by_a_hand()]
    tracked = [[o for o in r.objects if o.track_id is not None] for r in results]
    assert all(len(objects) == 2 for objects in tracked)
    pushed = next(o.track_id for o in tracked[-1] if abs(o.centroid[0] - PUSHED_TO) < 0.03)
    moving = [{o.track_id for o in objects if o.moving} for objects in tracked]
    assert moving[:10] == [set()] * 10 and moving[12:26] == [{pushed}] * 14 and moving[-6:] == [set()] * 6
    assert not any(o.moving for r in results for o in r.objects if o.track_id is None)  # the hand
    assert all(r.focus_id == pushed for r in results[12:26])
    message = VisionObjects.parse(VisionObjects.from_result(results[15], "camera").encode()).objects
    assert [o.moving for o in message] == [o.moving for o in results[15].objects]


def test_bad_frames_give_typed_results() -> None:
    pipeline = VisionPipeline()
    k = CameraIntrinsics.default()
    nan = RGBDFrame(np.zeros((480, 640, 3), np.uint8), np.full((480, 640), np.nan, np.float32), k)
    assert pipeline.process(nan).status is SegmentStatus.ALL_NAN
    empty = RGBDFrame(
        np.zeros((0, 0, 3), np.uint8), np.zeros((0, 0), np.float32), CameraIntrinsics(0, 0, 1, 1, 0, 0)
    )
    result = pipeline.process(empty)
    assert result.status is SegmentStatus.EMPTY and result.objects == [] and result.view is None
    flat = dataclasses.replace(nan, depth=np.full((480, 640), 0.8, np.float32))  # a wall: no table
    assert pipeline.process(flat).status is SegmentStatus.NO_PLANE
    message = VisionObjects.from_result(pipeline.process(flat), "camera")  # the one serialisation
    assert VisionObjects.parse(message.encode()) == message and message.status == "no_plane"


def test_cli_segment_json(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    _real(MUG)
    from bridge.commands import vision as command

    parser = argparse.ArgumentParser()
    command.register(parser.add_subparsers(dest="verb"))
    broken = tmp_path / "broken.pcd"
    broken.write_bytes(b"not a pcd")
    args = parser.parse_args(["vision", "segment", str(MUG), str(broken), "--json"])
    assert args.func(args) == 1  # one file was bad
    frames = json.loads(capsys.readouterr().out)["frames"]
    assert frames[0]["status"] == "ok" and len(frames[0]["objects"]) == 1
    assert set(frames[0]["objects"][0]) == {"bbox", "centroid", "point_count", "flags"}
    assert frames[1]["status"] == "error" and "broken.pcd" in frames[1]["message"]
    out = tmp_path / "show.png"
    args = parser.parse_args(["vision", "show", str(MUG), "--out", str(out)])
    assert args.func(args) == 0 and out.stat().st_size > 10_000
