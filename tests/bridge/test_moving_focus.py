"""Among several objects the one vision flags ``moving`` is the dialogue's focus; none moving is ambiguous."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import zenoh

from bridge import protocol
from bridge.config import ZenohSettings
from bridge.nodes.vision import Collection, VisionNode, wanted_object
from bridge.ports import SETTLED_FRAMES, Timeouts, ZenohPerception
from dialogue.ports import Scene
from vision.pipeline import FrameResult, ObjectReport
from vision.segment import SegmentStatus

ROBOT = "movingtest"


@pytest.fixture(scope="module")
def session() -> Iterator[zenoh.Session]:
    """One session on no port: the scene is fed by hand, nothing travels."""
    with zenoh.open(ZenohSettings(listen=[], robot=ROBOT).to_zenoh()) as session:
        yield session


@pytest.fixture
def perception(session: zenoh.Session) -> ZenohPerception:
    return ZenohPerception(session, ROBOT, Timeouts())


def _obj(track_id: int | None, moving: object = False, status: str = "tracking") -> dict[str, Any]:
    return {
        "track_id": track_id,
        "status": status,
        "bbox": [0, 0, 10, 10],
        "centroid": [0.0, 0.0, 0.8],
        "points": 900,
        "flags": [],
        "moving": moving,
    }


def _message(objects: list[dict[str, Any]], stamp: float, focus: int | None) -> protocol.VisionObjects:
    """A vision/objects message as it comes off the wire (parsed and checked by the protocol)."""
    raw = protocol.dumps({"stamp": stamp, "frame_id": "camera", "focus": focus, "objects": objects})
    return protocol.VisionObjects.parse(raw)


def _feed(perception: ZenohPerception, *objects: dict[str, Any], focus: int | None = 1) -> Scene:
    """The same vision/objects message for long enough that every track has settled."""
    for i in range(SETTLED_FRAMES):
        perception.update_scene(_message(list(objects), float(i), focus))
    return perception.scene()


def test_the_moving_one_of_two_objects_is_the_focus(perception: ZenohPerception) -> None:
    scene = _feed(perception, _obj(1), _obj(2, moving=True), focus=2)
    assert len(scene.objects) == 2
    assert scene.focus is not None and scene.focus.object_id == "2"


def test_two_objects_neither_moving_stay_ambiguous(perception: ZenohPerception) -> None:
    scene = _feed(perception, _obj(1), _obj(2), focus=1)  # vision's focus is its guess: the largest
    assert len(scene.objects) == 2 and scene.focus is None


def test_two_objects_both_moving_stay_ambiguous(perception: ZenohPerception) -> None:
    assert _feed(perception, _obj(1, moving=True), _obj(2, moving=True)).focus is None


def test_a_lost_or_untracked_mover_does_not_count(perception: ZenohPerception) -> None:
    scene = _feed(perception, _obj(1), _obj(2, moving=True, status="lost"), _obj(None, moving=True))
    assert [o.object_id for o in scene.objects] == ["1"] and scene.focus is not None


@pytest.mark.parametrize("flag", ["yes", 1, None, [True]])
def test_a_malformed_moving_bit_is_refused(perception: ZenohPerception, flag: object) -> None:
    with pytest.raises(protocol.ProtocolError) as refused:
        _feed(perception, _obj(1), _obj(2, moving=flag))
    assert refused.value.code == "malformed" and "moving" in str(refused.value)


def test_a_message_without_moving_bits_is_ambiguous(perception: ZenohPerception) -> None:
    """What an older vision node (or an older recording) publishes."""
    objects = [{k: v for k, v in _obj(i).items() if k != "moving"} for i in (1, 2)]
    assert _feed(perception, *objects).focus is None


def test_starting_to_move_one_resolves_the_choice(perception: ZenohPerception) -> None:
    """The dialogue waits for this on_scene to leave "which one?" by itself."""
    scenes: list[Scene] = []
    perception.on_scene = scenes.append
    _feed(perception, _obj(1), _obj(2))
    assert scenes[-1].focus is None
    _feed(perception, _obj(1, moving=True), _obj(2))
    assert scenes[-1].focus is not None and scenes[-1].focus.object_id == "1"


def _report(track_id: int | None, moving: bool, status: str = "tracking") -> ObjectReport:
    mask = np.zeros((48, 64), bool)
    mask[10:20, 10:20] = True
    return ObjectReport(track_id, status, (10, 10, 20, 20), (0.0, 0.0, 0.8), 100, [], mask, moving)


def _result(*objects: ObjectReport, focus: int | None) -> FrameResult:
    return FrameResult(0.0, SegmentStatus.OK, "", None, list(objects), focus, None)


def test_vision_publishes_each_objects_moving_bit_and_the_dialogue_reads_it(
    perception: ZenohPerception,
) -> None:
    result = _result(_report(1, False), _report(2, True), _report(None, False), focus=2)
    message = protocol.VisionObjects.parse(protocol.VisionObjects.from_result(result, "camera").encode())
    assert [o.moving for o in message.objects] == [False, True, False]
    for _ in range(SETTLED_FRAMES):
        perception.update_scene(message)
    focus = perception.scene().focus
    assert focus is not None and focus.object_id == "2"


def test_a_collection_among_still_objects_is_ambiguous(session: zenoh.Session) -> None:
    """Vision's focus among still objects is the largest: a collection must not take that guess."""
    node = VisionNode(session, ROBOT, features="handmade")
    still = _result(_report(1, False), _report(2, False), _report(3, True, "lost"), focus=1)
    assert wanted_object(still) is None
    collection = Collection(1, 10, None, wait_for_object=True)
    for _ in range(node.collect_config.ambiguous_frames):
        node._advance(collection, still)
    assert collection.status == "ambiguous"


def test_a_collection_with_one_object_moving_is_not_ambiguous(session: zenoh.Session) -> None:
    node = VisionNode(session, ROBOT, features="handmade")
    moved = _result(_report(1, False), _report(2, True), focus=2)
    assert wanted_object(moved) == 2
    assert wanted_object(_result(_report(1, False), focus=1)) == 1  # a lone object needs no moving
    collection = Collection(1, 10, None, wait_for_object=True)
    for _ in range(2 * node.collect_config.ambiguous_frames):
        node._advance(collection, moved)
    assert collection.status is None and collection.ambiguous == 0 and collection.absent == 0
