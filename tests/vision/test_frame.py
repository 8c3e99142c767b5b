"""The RGB-D frame and its wire encoding: round trips and clear errors on bad bytes."""

from __future__ import annotations

import io
import json
import struct

import numpy as np
import pytest
from PIL import Image

from vision.frame import (
    MAGIC,
    CameraIntrinsics,
    FrameDecodeError,
    FrameEncoding,
    RGBDFrame,
    decode_frame,
    downscale,
    encode_frame,
)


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
            "colour needs 12 bytes",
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


def smooth_frame() -> RGBDFrame:
    """A frame like a camera's (smooth colour), on which JPEG's loss is small."""
    k = CameraIntrinsics(width=64, height=48, fx=50.0, fy=50.0, cx=31.5, cy=23.5)
    v, u = np.indices((48, 64))
    color = np.stack([u * 4, v * 5, (u + v) * 2], axis=-1).astype(np.uint8)
    return RGBDFrame(color, make_frame().depth, k, stamp=3.0, frame_id="head")


def test_compressed_frames_keep_depth_exactly_and_colour_closely() -> None:
    frame = smooth_frame()
    data = encode_frame(frame, FrameEncoding.compressed())
    assert len(data) < 0.6 * len(encode_frame(frame))
    back = decode_frame(data)
    assert back.intrinsics == frame.intrinsics and back.stamp == 3.0
    assert np.array_equal(back.depth, frame.depth, equal_nan=True)  # PNG depth is lossless
    assert np.abs(back.color.astype(int) - frame.color).mean() < 3.0


def _compressed_parts(frame: RGBDFrame) -> tuple[dict, bytes, bytes]:
    data = encode_frame(frame, FrameEncoding.compressed())
    (hlen,) = struct.unpack("<I", data[8:12])
    header = json.loads(data[12 : 12 + hlen])
    body = data[12 + hlen :]
    return header, body[: header["color_bytes"]], body[header["color_bytes"] :]


def _png(array: np.ndarray) -> bytes:
    out = io.BytesIO()
    Image.fromarray(array).save(out, format="PNG")
    return out.getvalue()


def test_bad_compressed_frames_are_refused_with_the_reason() -> None:
    header, jpeg, png = _compressed_parts(smooth_frame())
    cases = {
        "does not decode": _with_header(header, b"\xff\xd8 not a jpeg" + png),
        "color_bytes": _with_header({**header, "color_bytes": "12"}, jpeg + png),
        "colour needs": _with_header({**header, "color_bytes": 10**7}, jpeg + png),
        "the header says 32x48": _with_header({**header, "width": 32}, jpeg + png),
        "expected 16-bit PNG": _with_header(header, jpeg + _png(np.zeros((48, 64), np.uint8))),
        "unknown colour encoding": _with_header({**header, "color_encoding": "webp"}, jpeg + png),
        "PNG depth does not decode": _with_header(header, jpeg + png[: len(png) // 2]),
    }
    for reason, data in cases.items():
        with pytest.raises(FrameDecodeError, match=reason):
            decode_frame(data)


def test_downscaling_keeps_the_points_where_they_were() -> None:
    frame = make_frame()
    small = downscale(frame, 2)
    assert small.shape == (24, 32) and small.intrinsics.fx == 25.0
    assert np.array_equal(small.depth, frame.depth[::2, ::2], equal_nan=True)
    assert np.allclose(small.points(), frame.points()[::2, ::2], equal_nan=True, atol=1e-6)
    assert np.abs(small.color[0, 0] - np.mean(frame.color[:2, :2], axis=(0, 1))).max() <= 0.5
    with pytest.raises(ValueError, match="cannot downscale"):
        downscale(frame, 5)
