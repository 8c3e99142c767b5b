"""The RGB-D frame and its wire encoding: round trips and clear errors on bad bytes."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from vision.frame import MAGIC, CameraIntrinsics, FrameDecodeError, RGBDFrame, decode_frame, encode_frame


def make_frame(seed: int = 0) -> RGBDFrame:
    rng = np.random.default_rng(seed)
    k = CameraIntrinsics(width=64, height=48, fx=50.0, fy=50.0, cx=31.5, cy=23.5)
    color = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
    depth = (rng.integers(500, 1500, (48, 64)).astype(np.float32) / np.float32(1000.0)).astype(np.float32)
    depth[rng.random((48, 64)) < 0.1] = np.nan
    return RGBDFrame(color, depth, k, stamp=12.5, frame_id="head")


@pytest.mark.parametrize("encoding", ["16UC1", "32FC1"])
def test_round_trip_is_bit_exact_for_millimetre_depth(encoding: str) -> None:
    frame = make_frame()
    data = encode_frame(frame, encoding)  # type: ignore[arg-type]
    back = decode_frame(data)
    assert back.intrinsics == frame.intrinsics and back.stamp == 12.5 and back.frame_id == "head"
    assert np.array_equal(back.color, frame.color)
    assert np.array_equal(back.depth, frame.depth, equal_nan=True)
    assert encode_frame(back, encoding) == data  # type: ignore[arg-type]


def test_points_back_project_through_the_intrinsics() -> None:
    frame = make_frame()
    points = frame.points()
    v, u = 10, 40
    z = frame.depth[v, u]
    if np.isnan(z):
        assert np.isnan(points[v, u]).all()
    else:
        k = frame.intrinsics
        assert points[v, u] == pytest.approx([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], rel=1e-5)


def _with_header(header: dict, body: bytes) -> bytes:
    head = json.dumps(header).encode()
    return MAGIC + struct.pack("<I", len(head)) + head + body


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        (b"", "bad magic"),
        (b"PNG\x00" * 10, "bad magic"),
        (MAGIC + struct.pack("<I", 999999), "header length"),
        (MAGIC + struct.pack("<I", 3) + b"{x}", "not JSON"),
        (_with_header({"width": 2}, b""), "keys"),
        (
            _with_header(
                dict(
                    width=2, height=2, fx=1, fy=1, cx=1, cy=1, stamp=0, frame_id="c", depth_encoding="16UC1"
                ),
                b"\x00" * 7,
            ),
            "needs 20 bytes",
        ),
        (
            _with_header(
                dict(
                    width=-2, height=2, fx=1, fy=1, cx=1, cy=1, stamp=0, frame_id="c", depth_encoding="16UC1"
                ),
                b"",
            ),
            "bad image size",
        ),
        (
            _with_header(
                dict(width=2, height=2, fx=1, fy=1, cx=1, cy=1, stamp=0, frame_id="c", depth_encoding="rgb"),
                b"",
            ),
            "unknown depth encoding",
        ),
    ],
)
def test_bad_bytes_give_a_clear_error(data: bytes, needle: str) -> None:
    with pytest.raises(FrameDecodeError, match=needle):
        decode_frame(data)


def test_frame_rejects_misshapen_arrays() -> None:
    k = CameraIntrinsics(width=4, height=3, fx=1, fy=1, cx=1, cy=1)
    with pytest.raises(ValueError, match="colour"):
        RGBDFrame(np.zeros((3, 4), np.uint8), np.zeros((3, 4), np.float32), k)
