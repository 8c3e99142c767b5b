"""Every key of docs/PROTOCOL.md has its message class, and the docs and the code agree."""

from __future__ import annotations

import re
from dataclasses import fields
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bridge import protocol

DOCS = Path(__file__).resolve().parents[2] / "docs" / "PROTOCOL.md"
TEXT = DOCS.read_text()


def _sections() -> dict[str, str]:
    """Each ``### `` section of the Keys chapter, by the keys its heading names."""
    out: dict[str, str] = {}
    for section in TEXT.split("\n### ")[1:]:
        heading = section.split("\n", 1)[0]
        for name in re.findall(r"`([^`]+)`", heading.split(" — ")[0]):
            out[name] = section
    return out


def _section_of(relative: str) -> str:
    sections = _sections()
    if relative in sections:
        return sections[relative]
    return next(s for s in sections.values() if f"**`{relative}`**" in s)  # vision/progress, vision/cancel


def test_every_documented_key_has_its_message_class() -> None:
    documented = set(_sections())
    coded = set(protocol.MESSAGES) | set(protocol.BINARY_KEYS) | set(protocol.TOKEN_KEYS)
    bold = {k for k in protocol.MESSAGES if f"**`{k}`**" in TEXT}
    assert documented | bold == coded


def test_the_generated_table_in_the_docs_is_the_codes() -> None:
    begin, end = "<!-- BEGIN generated: bridge.protocol.message_table() -->\n", "\n<!-- END generated -->"
    assert begin in TEXT, "docs/PROTOCOL.md lost its generated table"
    table = TEXT.split(begin, 1)[1].split(end, 1)[0]
    assert table == protocol.message_table(), "regenerate the table: protocol.message_table()"


@pytest.mark.parametrize("relative", list(protocol.MESSAGES))
def test_every_field_of_a_key_is_documented_in_its_section(relative: str) -> None:
    section = _section_of(relative)
    for cls in protocol.MESSAGES[relative]:
        names = [f.name for f in fields(cls)]  # type: ignore[arg-type]
        if cls is protocol.ErrorEvent:  # described under "Error handling", its error nested
            names, section = ["component", "key", "error", "code", "message"], TEXT
        missing = [n for n in names if f'"{n}"' not in section and f"`{n}`" not in section]
        assert not missing, f"{cls.__name__}: fields {missing} are not in the docs' {relative} section"


EXAMPLES: list[protocol.Message] = [
    protocol.SpeechIn("What is this?", "asr", 0.93, 1.5),
    protocol.SpeechOut("It's a shampoo.", 2.0),
    protocol.CollectRequest(7, 30, 20.0, "3", True, True),
    protocol.CollectProgress(7, 12, 30, 3.0, 2.5),
    protocol.CollectCancel(7),
    protocol.SceneRequest("synthetic:mug", 10, "synthetic:empty"),
    protocol.SceneReply("synthetic:mug", 12),
    protocol.ParseRequest("This is a box of cookies"),
    protocol.ParseReply("x", "request_learn", 0.97, "box", (protocol.Ranked("request_learn", 0.97),)),
    protocol.LearnReply("mug", True, 30, 12),
    protocol.RecognizeReply("mug", "mug", True, 0.8, 0.1, (protocol.Candidate("mug", 0.1, 0.8),)),
    protocol.ForgetRequest("mug"),
    protocol.ForgetReply("mug", True),
    protocol.LabelsRequest(),
    protocol.LabelsReply((protocol.LabelInfo("mug", ("cup",), 3, 30),)),
    protocol.AliasRequest("cup", "mug"),
    protocol.AliasReply("mug", ("cup",)),
    protocol.DialogueState("learning", "confirming_label", "confirm", "mug", 12, 30, 4.0, (("a", "b"),)),
    protocol.ErrorEvent("nlu", "nlu/parse", "restarted", "the server died"),
]


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: type(m).__name__)
def test_every_message_survives_its_own_round_trip(message: protocol.Message) -> None:
    assert type(message).parse(message.encode()) == message


def test_feature_messages_round_trip() -> None:
    features = np.random.default_rng(0).normal(size=(3, 8)).astype(np.float32)
    learn = protocol.LearnRequest.parse(protocol.LearnRequest("mug", features, "bb").encode())
    assert learn.label == "mug" and np.array_equal(learn.features, features)
    reply = protocol.CollectReply(1, "complete", "3", 3, "bb", features)
    parsed = protocol.CollectReply.parse(reply.encode()).features
    assert parsed is not None and np.array_equal(parsed, features)


def _refused(cls: type[protocol.Message], payload: Any) -> protocol.ProtocolError:
    raw = payload if isinstance(payload, bytes) else protocol.dumps(payload)
    with pytest.raises(protocol.ProtocolError) as refused:
        cls.parse(raw)
    return refused.value


def test_a_state_change_maps_field_for_field_onto_its_message() -> None:
    from dialogue.ports import StateChange

    assert [f.name for f in fields(StateChange)] == [f.name for f in fields(protocol.DialogueState)]
    change = StateChange("learning", "confirming_label", "confirm", "mug", 12, 30, 4.0, {"confidence": "0.8"})
    message = protocol.DialogueState.from_change(change)
    assert message == protocol.DialogueState(
        "learning", "confirming_label", "confirm", "mug", 12, 30, 4.0, (("confidence", "0.8"),)
    )
    assert protocol.DialogueState.parse(message.encode()) == message


def test_deep_nesting_is_malformed_on_every_key() -> None:
    """F6: 1500 levels used to end in RecursionError, answered with code ``internal``."""
    deep = b'{"text":' + b"[" * 1500 + b"]" * 1500 + b"}"
    for classes in protocol.MESSAGES.values():
        assert _refused(classes[0], deep).code == "malformed"
    shallow_but_over = b'{"text":' + b"[" * (protocol.MAX_DEPTH + 1) + b"]" * (protocol.MAX_DEPTH + 1) + b"}"
    assert "nested" in str(_refused(protocol.SpeechIn, shallow_but_over))


def test_nlu_text_beyond_ten_kib_is_refused() -> None:
    """F7: 10,241 characters used to be parsed."""
    assert protocol.ParseRequest.parse(protocol.dumps({"text": "a" * 10 * 1024})).text
    assert _refused(protocol.ParseRequest, {"text": "a" * (10 * 1024 + 1)}).code == "too_large"


@pytest.mark.parametrize("value", [3e38, 0.0, 1e7])
def test_features_that_cannot_be_normalised_are_refused(value: float) -> None:
    """F8: all-3e38 views are finite float32 whose norm overflows; zero views have no direction."""
    features = protocol.encode_array(np.full((2, 16), value, np.float32))
    for cls in (protocol.LearnRequest, protocol.RecognizeRequest):
        error = _refused(cls, {"label": "mug", "features": features, "backbone": "bb"})
        assert error.code == "malformed" and "norm" in str(error)


def test_collect_limits() -> None:
    """F9: a collection may not ask for 200 views for 120 s."""
    good = {"request_id": 1, "count": 30, "timeout_s": 30.0}
    assert protocol.CollectRequest.parse(protocol.dumps(good)).count == 30
    assert "count" in str(
        _refused(protocol.CollectRequest, {**good, "count": protocol.MAX_COLLECT_VIEWS + 1})
    )
    too_long = {**good, "timeout_s": protocol.MAX_COLLECT_TIMEOUT_S + 1}
    assert "timeout_s" in str(_refused(protocol.CollectRequest, too_long))
    assert "track_id" in str(_refused(protocol.CollectRequest, {**good, "track_id": "../x"}))


@pytest.mark.parametrize(
    "payload",
    [
        {"stamp": float("nan"), "objects": []},
        {"stamp": 1.0, "objects": [{"track_id": 1}]},
        {"stamp": 1.0, "objects": "many"},
        {"stamp": "now", "objects": []},
        {"objects": []},
    ],
)
def test_bad_vision_objects_are_refused(payload: dict[str, Any]) -> None:
    raw = protocol.json.dumps(payload).encode()  # NaN as the JSON constant a hostile client sends
    assert _refused(protocol.VisionObjects, raw).code == "malformed"


def test_a_reply_is_checked_against_its_own_limit() -> None:
    big = protocol.dumps({"labels": [], "pad": "x" * (8 * protocol.KIB)})
    assert protocol.LabelsReply.parse(big).labels == ()
    assert _refused(protocol.LabelsRequest, big).code == "too_large"


def test_the_learner_also_refuses_features_whose_norm_overflows() -> None:
    """F8 behind the boundary: gwr's L2 normalisation must not turn 3e38 views into zero weights."""
    from gwr.learner import Learner

    learner = Learner()
    with pytest.raises(ValueError, match="overflowing"):
        learner.learn("poison", np.full((3, 16), 3e38, np.float32))
    assert not len(learner)


def test_the_recorder_keeps_good_messages_and_drops_bad_ones(tmp_path: Path) -> None:
    """A recording holds only messages that parse, so a replay never publishes a refused one."""
    import time

    import zenoh

    from bridge.config import ZenohSettings
    from bridge.recording import SessionRecorder
    from vision.recording import SessionReader

    path = tmp_path / "session.mcap"
    with zenoh.open(ZenohSettings(listen=[], robot="rec").to_zenoh()) as session:
        recorder = SessionRecorder(session, "rec", path, frames=False)
        key = protocol.key("rec", protocol.SPEECH_IN)
        for payload in (
            protocol.SpeechIn("first").encode(),
            b'{"text": NaN}',
            protocol.SpeechIn("last").encode(),
        ):
            session.put(key, payload)
        deadline = time.monotonic() + 10
        while recorder.counts.get(protocol.SPEECH_IN, 0) < 2 and time.monotonic() < deadline:
            time.sleep(0.05)
        recorder.close()
    said = [protocol.SpeechIn.parse(r.payload).text for r in SessionReader(path, strict=True)]
    assert said == ["first", "last"]


def test_the_recorder_notes_at_once_and_writes_in_arrival_order(tmp_path: Path) -> None:
    """A slow write (a frame's chunk) holds up neither Zenoh's callbacks nor the order of the file, and
    the demo's teacher can wait until the robot's lines have arrived before it answers them."""
    import threading

    import zenoh

    from bridge.config import ZenohSettings
    from bridge.recording import SessionRecorder
    from vision.recording import SessionReader

    path = tmp_path / "session.mcap"
    with zenoh.open(ZenohSettings(listen=[], robot="rec").to_zenoh()) as session:
        recorder = SessionRecorder(session, "rec", path, frames=False)
        write, release = recorder.writer.write, threading.Event()

        def stalled_write(*args: Any) -> None:
            release.wait(10)
            write(*args)

        recorder.writer.write = stalled_write  # type: ignore[method-assign]
        said, heard = protocol.key("rec", protocol.SPEECH_OUT), protocol.key("rec", protocol.SPEECH_IN)
        for turn in range(5):
            session.put(said, protocol.SpeechOut(f"It's a mug {turn}.").encode())
            assert recorder.wait_noted(protocol.SPEECH_OUT, turn + 1, 5.0)  # while nothing is written
            session.put(heard, protocol.SpeechIn("Yes.").encode())
        assert not recorder.counts
        assert not recorder.wait_noted(protocol.SPEECH_OUT, 6, 0.1)
        release.set()
        recorder.close()
    keys = [r.key for r in SessionReader(path, strict=True)]
    assert keys == [protocol.SPEECH_OUT, protocol.SPEECH_IN] * 5, keys


@pytest.mark.parametrize("remote", [False, True], ids=["same session", "over loopback"])
def test_the_recorder_writes_messages_on_different_keys_in_the_order_they_were_published(
    tmp_path: Path, remote: bool
) -> None:
    """Nobody waits here: the robot's lines and the user's answers go out back to back on their two
    keys, and the file holds them in publishing order (a Python thread per key's subscriber, zenoh-
    python's default, reordered them)."""
    from bridge.recording import SessionRecorder
    from bridge.world import open_loopback_pair
    from vision.recording import SessionReader

    path, turns = tmp_path / "session.mcap", 200
    with open_loopback_pair() as (robot, client):
        recorder = SessionRecorder(client if remote else robot, "rec", path, frames=False)
        said, heard = (
            robot.declare_publisher(protocol.key("rec", relative))
            for relative in (protocol.SPEECH_OUT, protocol.SPEECH_IN)
        )
        _wait_matching(said, heard)
        for turn in range(turns):
            said.put(protocol.SpeechOut(f"robot {turn}").encode())
            heard.put(protocol.SpeechIn(f"user {turn}").encode())
        assert recorder.wait_noted(protocol.SPEECH_IN, turns, 30.0)
        recorder.close()
    texts = [protocol.MESSAGES[r.key][0].parse(r.payload).text for r in SessionReader(path, strict=True)]
    assert texts == [line for turn in range(turns) for line in (f"robot {turn}", f"user {turn}")]


@pytest.mark.parametrize("frames", [False, True])
def test_a_recorder_without_frames_is_not_sent_them(tmp_path: Path, frames: bool) -> None:
    """``--no-frames``: the camera's frames do not even travel to the recorder's session."""
    from bridge.recording import SessionRecorder
    from bridge.world import open_loopback_pair

    with open_loopback_pair() as (robot, client):
        recorder = SessionRecorder(client, "rec", tmp_path / "session.mcap", frames=frames)
        camera, errors = (
            robot.declare_publisher(protocol.key("rec", relative))
            for relative in (protocol.CAMERA_RGBD, protocol.ERRORS)
        )
        _wait_matching(errors)  # the recorder's last subscription has reached the robot's session
        if frames:
            _wait_matching(camera)
        assert camera.matching_status.matching is frames
        recorder.close()


def _wait_matching(*publishers: Any) -> None:
    """Until each publisher has a subscriber (a declaration takes a moment to cross the link)."""
    import time

    deadline = time.monotonic() + 30.0
    while not all(p.matching_status.matching for p in publishers):
        assert time.monotonic() < deadline, "the recorder's subscriptions did not arrive"
        time.sleep(0.01)


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=5),
    max_leaves=20,
)
FIELD_NAMES = sorted(
    {f.name for classes in protocol.MESSAGES.values() for cls in classes for f in fields(cls)}  # type: ignore[arg-type]
    | {"error", "encoding", "size", "counts", "dtype", "shape", "data", "coefficients", "inliers"}
)
OBJECTS = st.dictionaries(st.sampled_from(FIELD_NAMES), JSON_VALUES, max_size=8)


@settings(max_examples=300, deadline=None)
@given(
    cls=st.sampled_from([cls for classes in protocol.MESSAGES.values() for cls in classes]),
    obj=OBJECTS,
)
def test_any_json_object_parses_or_gives_a_typed_error(
    cls: type[protocol.Message], obj: dict[str, Any]
) -> None:
    """Whatever a client sends, ``parse`` answers a message or a ProtocolError, never another
    exception (which a node would report as ``internal``, with a traceback)."""
    payload = protocol.json.dumps(obj).encode()  # NaN and infinity as a hostile client sends them
    try:
        message = cls.parse(payload)
    except protocol.ProtocolError as exc:
        assert exc.code in ("malformed", "too_large")
    else:
        assert type(message).parse(message.encode()) == message or cls in (
            protocol.LearnRequest,
            protocol.RecognizeRequest,
            protocol.CollectReply,
        )
