"""The scene is decided once, by vision (SceneJudge on the tracker's focus), and read by everyone:
among several objects the moved one is the focus, none moving is ambiguous, a young track waits."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.nodes.vision import Collection, SceneJudge, VisionNode
from bridge.ports import Timeouts, ZenohPerception
from dialogue.ports import Scene
from vision.pipeline import FrameResult, ObjectReport
from vision.segment import SegmentStatus
from vision.track import TrackerConfig

ROBOT = "movingtest"
SETTLE = TrackerConfig().confirm_frames


@pytest.fixture(scope="module")
def session() -> Iterator[zenoh.Session]:
    """One session on no port: the scene is fed by hand, nothing travels."""
    with zenoh.open(ZenohSettings(listen=[], robot=ROBOT).to_zenoh()) as session:
        yield session


@pytest.fixture
def perception(session: zenoh.Session) -> ZenohPerception:
    return ZenohPerception(session, ROBOT, Timeouts())


def _report(track_id: int | None, moving: bool = False, status: str = "tracking") -> ObjectReport:
    mask = np.zeros((48, 64), bool)
    mask[10:20, 10:20] = True
    return ObjectReport(track_id, status, (10, 10, 20, 20), (0.0, 0.0, 0.8), 100, [], mask, moving)


def _result(*objects: ObjectReport, focus: int | None) -> FrameResult:
    return FrameResult(0.0, SegmentStatus.OK, "", None, list(objects), focus, None)


def _publish(judge: SceneJudge, result: FrameResult) -> protocol.VisionObjects:
    """What vision publishes for ``result``, as the dialogue parses it off the wire."""
    message = protocol.VisionObjects.from_result(result, "camera", judge.decide(result))
    return protocol.VisionObjects.parse(message.encode())


def _feed(perception: ZenohPerception, *objects: ObjectReport, focus: int | None = 1) -> Scene:
    """The same frame for long enough that every track has settled."""
    judge = SceneJudge(SETTLE)
    for _ in range(SETTLE):
        perception.update_scene(_publish(judge, _result(*objects, focus=focus)))
    return perception.scene()


def test_the_moving_one_of_two_objects_is_the_focus(perception: ZenohPerception) -> None:
    scene = _feed(perception, _report(1), _report(2, moving=True), focus=2)
    assert len(scene.objects) == 2
    assert scene.focus is not None and scene.focus.object_id == "2"


def test_two_objects_neither_moving_stay_ambiguous(perception: ZenohPerception) -> None:
    scene = _feed(
        perception, _report(1), _report(2), focus=1
    )  # the tracker's focus is its guess: the largest
    assert len(scene.objects) == 2 and scene.focus is None


def test_two_moving_objects_follow_the_trackers_choice(perception: ZenohPerception) -> None:
    """One owner: the tracker's focus is the one moving most; nobody decides it again."""
    scene = _feed(perception, _report(1, moving=True), _report(2, moving=True), focus=2)
    assert scene.focus is not None and scene.focus.object_id == "2"


def test_a_lost_or_untracked_mover_does_not_count(perception: ZenohPerception) -> None:
    scene = _feed(perception, _report(1), _report(2, True, "lost"), _report(None, True), focus=2)
    assert [o.object_id for o in scene.objects] == ["1"] and scene.focus is not None


def test_a_young_track_waits_until_it_has_settled() -> None:
    """A track younger than the tracker's confirmation may still be the hand."""
    judge = SceneJudge(SETTLE)
    for _ in range(SETTLE):
        judge.decide(_result(_report(1), focus=1))
    young = judge.decide(_result(_report(1), _report(2, moving=True), focus=2))
    assert young.candidates == (1,) and young.focus == 1
    for _ in range(SETTLE):
        settled = judge.decide(_result(_report(1), _report(2, moving=True), focus=2))
    assert settled.candidates == (1, 2) and settled.focus == 2 and settled.moving == (2,)


def test_alone_a_young_track_counts_at_once() -> None:
    assert SceneJudge(SETTLE).decide(_result(_report(4), focus=4)).focus == 4


def test_a_message_without_a_decision_shows_nothing(perception: ZenohPerception) -> None:
    """What an older vision node (or an older recording) publishes."""
    old = protocol.VisionObjects.from_result(_result(_report(1), focus=1), "camera")  # scene None
    raw = old.encode()
    assert b'"scene"' not in raw
    perception.update_scene(protocol.VisionObjects.parse(raw))
    assert perception.scene() == Scene()


@pytest.mark.parametrize(
    "scene",
    [
        {"candidates": [1, 2], "focus": 3, "ambiguous": False, "moving": []},
        {"candidates": [1, 2], "focus": None, "ambiguous": False, "moving": []},
        {"candidates": [1], "focus": 1, "ambiguous": False, "moving": [5]},
        {"candidates": "1", "focus": 1, "ambiguous": False, "moving": []},
    ],
)
def test_an_inconsistent_decision_is_refused(scene: dict[str, Any]) -> None:
    with pytest.raises(protocol.ProtocolError):
        protocol.VisionObjects.parse(protocol.dumps({"stamp": 1.0, "objects": [], "scene": scene}))


def test_starting_to_move_one_resolves_the_choice(perception: ZenohPerception) -> None:
    """The dialogue waits for this on_scene to leave "which one?" by itself."""
    scenes: list[Scene] = []
    perception.on_scene = scenes.append
    _feed(perception, _report(1), _report(2))
    assert scenes[-1].focus is None
    _feed(perception, _report(1, moving=True), _report(2), focus=1)
    assert scenes[-1].focus is not None and scenes[-1].focus.object_id == "1"


def _collect(node: VisionNode, result: FrameResult, frames: int) -> Collection:
    judge, collection = SceneJudge(SETTLE), Collection(1, 10, None, wait_for_object=True)
    for _ in range(frames):
        node._advance(collection, result, judge.decide(result))
    return collection


def test_a_collection_among_still_objects_is_ambiguous(session: zenoh.Session) -> None:
    """The tracker's focus among still objects is the largest: a collection must not take that guess."""
    node = VisionNode(session, ROBOT, features="handmade")
    still = _result(_report(1), _report(2), _report(3, True, "lost"), focus=1)
    assert _collect(node, still, node.collect_config.ambiguous_frames).status == "ambiguous"


def test_a_collection_with_one_object_moving_is_not_ambiguous(session: zenoh.Session) -> None:
    node = VisionNode(session, ROBOT, features="handmade")
    moved = _result(_report(1), _report(2, True), focus=2)
    collection = _collect(node, moved, 2 * node.collect_config.ambiguous_frames)
    assert collection.status is None and collection.ambiguous == 0 and collection.absent == 0
    alone = _collect(node, _result(_report(1), focus=1), 2 * node.collect_config.ambiguous_frames)
    assert alone.status is None and alone.absent == 0  # a lone object needs no moving
