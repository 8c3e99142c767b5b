"""MCAP session recordings: bit-exact round trip, streaming, and bad input."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from vision.frame import CameraIntrinsics, RGBDFrame, encode_frame
from vision.recording import Channels, RecordingError, SessionReader, SessionWriter, summarize

# vision.recording knows encodings, not keys: the caller names the channels (the bridge after its keys).
CHANNELS = Channels("camera/rgbd", ("speech/in", "speech/out", "dialogue/state"))
FRAME_KEY = CHANNELS.frames
K = CameraIntrinsics(width=64, height=48, fx=50.0, fy=50.0, cx=31.5, cy=23.5)


def _frame(rng: np.random.Generator, stamp: float, quantised: bool) -> RGBDFrame:
    depth = rng.uniform(0.5, 2.0, (48, 64)).astype(np.float32)
    if quantised:  # what a 16UC1 sensor delivers: whole millimetres
        depth = np.rint(depth * 1000).astype(np.float32) / np.float32(1000)
    depth[rng.random((48, 64)) < 0.1] = np.nan
    color = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    return RGBDFrame(color, depth, K, stamp=stamp, frame_id="head")


@pytest.mark.parametrize(("encoding", "quantised"), [("32FC1", False), ("16UC1", True)])
def test_frames_and_utterances_round_trip_bit_exactly(tmp_path: Path, encoding: str, quantised: bool) -> None:
    rng = np.random.default_rng(1)
    frames = [_frame(rng, i / 15, quantised) for i in range(6)]
    said = {"text": "This is a box of cookies", "source": "asr", "confidence": 0.83, "stamp": 0.1}
    path = tmp_path / "session.mcap"
    with SessionWriter(path, depth_encoding=encoding, channels=CHANNELS) as writer:  # type: ignore[arg-type]
        for i, frame in enumerate(frames):
            writer.write_frame(frame)
            if i == 2:
                writer.write_json("speech/in", said, 0.1)
                writer.write_json("speech/out", {"text": "Got it!", "stamp": 0.2}, 0.2)
                writer.write_json("dialogue/state", {"state": "learning"}, 0.2)
    records = list(SessionReader(path, strict=True))
    assert [r.key for r in records].count(FRAME_KEY) == 6
    speech = [r for r in records if r.key == "speech/in"]
    assert speech[0].json() == said and speech[0].stamp == pytest.approx(0.1)
    decoded = list(SessionReader(path, strict=True).frames())
    for original, back in zip(frames, decoded, strict=True):
        np.testing.assert_array_equal(original.color, back.color)
        assert original.depth.tobytes() == back.depth.tobytes()  # NaNs included, bit for bit
        assert (back.stamp, back.frame_id, back.intrinsics) == (original.stamp, original.frame_id, K)
    raw = encode_frame(frames[0], encoding)  # type: ignore[arg-type]
    assert records[0].payload == raw
    assert summarize(path)["messages"] == {FRAME_KEY: 6, "speech/in": 1, "speech/out": 1, "dialogue/state": 1}


def test_reading_streams_without_loading_the_file(tmp_path: Path) -> None:
    """Records come out before the reader has seen the end of the file (it is a generator)."""
    rng = np.random.default_rng(2)
    path = tmp_path / "long.mcap"
    with SessionWriter(path, chunk_size=64 * 1024, channels=CHANNELS) as writer:
        for i in range(40):
            writer.write_frame(_frame(rng, i / 15, True))
    records = SessionReader(path).records()
    first = next(records)
    assert first.key == FRAME_KEY
    assert sum(1 for _ in records) == 39


def test_writer_rejects_bad_input(tmp_path: Path) -> None:
    with SessionWriter(tmp_path / "bad.mcap", channels=CHANNELS) as writer:
        with pytest.raises(RecordingError, match="unknown channel 'memory/secret'"):
            writer.write_json("memory/secret", {"a": 1}, 0.0)
        with pytest.raises(RecordingError, match="camera/rgbd"):
            writer.write(FRAME_KEY, b"APRGBD01" + b"\x00" * 20, 0.0)
        with pytest.raises(RecordingError, match="not JSON"):
            writer.write("speech/in", b"\xff{", 0.0)
        with pytest.raises(RecordingError, match="timestamp"):
            writer.write_json("speech/in", {"text": "hi"}, float("nan"))
    with pytest.raises(RecordingError, match="already closed"):
        writer.write_json("speech/in", {"text": "late"}, 1.0)
    with pytest.raises(RecordingError, match="no such recording"):
        SessionReader(tmp_path / "absent.mcap")


def _foreign_recording(path: Path, frame_payload: bytes) -> None:
    """A file written with plain mcap: an unknown channel and a frame of the wrong size."""
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        cam = writer.register_channel(FRAME_KEY, "apprentice-rgbd", 0)
        other = writer.register_channel("robot/battery", "json", 0)
        speech = writer.register_channel("speech/in", "json", 0)
        writer.add_message(other, log_time=1, data=b'{"level": 0.5}', publish_time=1)
        writer.add_message(cam, log_time=2, data=frame_payload, publish_time=2)
        writer.add_message(speech, log_time=3, data=json.dumps({"text": "hello"}).encode(), publish_time=3)
        writer.finish()


def test_reader_skips_unknown_channels_and_bad_frames_with_warnings(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    good = encode_frame(_frame(np.random.default_rng(3), 0.0, True))
    path = tmp_path / "foreign.mcap"
    _foreign_recording(path, good[:-10])  # a frame ten bytes short
    with caplog.at_level(logging.WARNING):
        keys = [r.key for r in SessionReader(path, channels=CHANNELS)]
        frames = list(SessionReader(path, channels=CHANNELS).frames())
    assert keys == [FRAME_KEY, "speech/in"]
    assert frames == []
    text = caplog.text
    assert "unknown channel 'robot/battery'" in text and "needs 6144 bytes" in text and str(path) in text
    with pytest.raises(RecordingError, match="unknown channel"):
        list(SessionReader(path, strict=True, channels=CHANNELS))
    # Without channels the reader takes every channel by its message encoding.
    records = list(SessionReader(path))
    assert [(r.key, r.is_frame) for r in records] == [
        ("robot/battery", False),
        (FRAME_KEY, True),
        ("speech/in", False),
    ]


def test_channels_are_the_callers_and_distinct(tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    path = tmp_path / "named.mcap"
    with SessionWriter(path, channels=Channels("eyes", ("ears",))) as writer:
        writer.write_frame(_frame(rng, 0.0, True))
        writer.write_json("ears", {"text": "hi"}, 0.1)
        with pytest.raises(RecordingError, match="not JSON"):
            writer.write("ears", encode_frame(_frame(rng, 0.2, True)), 0.2)
    assert summarize(path)["messages"] == {"eyes": 1, "ears": 1}
    assert len(list(SessionReader(path).frames())) == 1
    with pytest.raises(RecordingError, match="distinct"):
        Channels("eyes", ("eyes",))


def test_truncated_file_yields_what_precedes_the_damage(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    rng = np.random.default_rng(4)
    path = tmp_path / "cut.mcap"
    with SessionWriter(path, chunk_size=16 * 1024, channels=CHANNELS) as writer:
        for i in range(10):
            writer.write_frame(_frame(rng, i / 15, True))
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with caplog.at_level(logging.WARNING):
        frames = list(SessionReader(path).frames())
    assert 2 <= len(frames) < 10
    assert "truncated" in caplog.text
    with pytest.raises(RecordingError, match="truncated"):
        list(SessionReader(path, strict=True).frames())
    path.write_bytes(b"not an mcap file at all")
    with pytest.raises(RecordingError, match="truncated or corrupt"):
        list(SessionReader(path, strict=True))
