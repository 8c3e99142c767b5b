"""The RGB-D frame every source produces and every consumer reads, and its binary encoding.

A frame is organised: pixel (v, u) of the colour image, of the depth map and of the point
cloud refer to the same ray, so masks computed on 3-D points index the images directly.

Wire encoding (used on ``camera/rgbd`` and in recordings; see docs/PROTOCOL.md)::

    magic   8 bytes  b"APRGBD01"
    hlen    uint32 little-endian, length of the JSON header
    header  UTF-8 JSON: width, height, fx, fy, cx, cy, stamp, frame_id, depth_encoding
    colour  height*width*3 bytes, RGB8, row-major
    depth   height*width*2 bytes uint16 LE millimetres, 0 = missing   ("16UC1", the default)
            or height*width*4 bytes float32 LE metres, NaN = missing  ("32FC1")

The encoding is plain bytes (never pickle), so any language can read it.
"""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

MAGIC = b"APRGBD01"
MAX_PIXELS = 4096 * 4096
DepthEncoding = Literal["16UC1", "32FC1"]
_HEADER_KEYS = ("width", "height", "fx", "fy", "cx", "cy", "stamp", "frame_id", "depth_encoding")


class FrameDecodeError(ValueError):
    """A byte string is not a valid encoded frame; the message says what is wrong."""


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an image of ``width`` x ``height`` pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def default(cls) -> CameraIntrinsics:
        """The 640x480 head camera of the synthetic corpus (an Asus Xtion / Kinect-like camera)."""
        return cls(width=640, height=480, fx=525.0, fy=525.0, cx=319.5, cy=239.5)

    def matrix(self) -> npt.NDArray[np.float64]:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass
class RGBDFrame:
    """One organised RGB-D frame: colour (H, W, 3) uint8 and depth (H, W) float32 metres, NaN = missing."""

    color: npt.NDArray[np.uint8]
    depth: npt.NDArray[np.float32]
    intrinsics: CameraIntrinsics
    stamp: float = 0.0
    frame_id: str = "camera"
    metadata: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        h, w = self.intrinsics.height, self.intrinsics.width
        if self.color.shape != (h, w, 3) or self.color.dtype != np.uint8:
            raise ValueError(f"colour must be uint8 ({h}, {w}, 3), got {self.color.dtype} {self.color.shape}")
        if self.depth.shape != (h, w) or self.depth.dtype != np.float32:
            raise ValueError(f"depth must be float32 ({h}, {w}), got {self.depth.dtype} {self.depth.shape}")

    @property
    def shape(self) -> tuple[int, int]:
        return self.intrinsics.height, self.intrinsics.width

    def points(self) -> npt.NDArray[np.float32]:
        """Back-project every pixel to camera coordinates: (H, W, 3) metres, NaN where depth is missing."""
        k = self.intrinsics
        v, u = np.indices((k.height, k.width), dtype=np.float32)
        z = self.depth
        x = (u - np.float32(k.cx)) * z / np.float32(k.fx)
        y = (v - np.float32(k.cy)) * z / np.float32(k.fy)
        return np.stack([x, y, z], axis=-1)


def encode_frame(frame: RGBDFrame, depth_encoding: DepthEncoding = "16UC1") -> bytes:
    """Serialise a frame to the wire encoding described in the module docstring."""
    k = frame.intrinsics
    header = {
        "width": k.width,
        "height": k.height,
        "fx": k.fx,
        "fy": k.fy,
        "cx": k.cx,
        "cy": k.cy,
        "stamp": frame.stamp,
        "frame_id": frame.frame_id,
        "depth_encoding": depth_encoding,
    }
    head = json.dumps(header).encode()
    if depth_encoding == "16UC1":
        mm = np.nan_to_num(frame.depth * np.float32(1000.0), nan=0.0)
        depth_bytes = np.clip(np.rint(mm), 0, 65535).astype("<u2").tobytes()
    else:
        depth_bytes = frame.depth.astype("<f4").tobytes()
    return b"".join([MAGIC, struct.pack("<I", len(head)), head, frame.color.tobytes(), depth_bytes])


def decode_frame(data: bytes | bytearray | memoryview) -> RGBDFrame:
    """Parse the wire encoding; raises FrameDecodeError naming what is wrong."""
    buf = memoryview(data)
    if len(buf) < 12 or bytes(buf[:8]) != MAGIC:
        raise FrameDecodeError("not an RGB-D frame (bad magic)")
    (hlen,) = struct.unpack("<I", buf[8:12])
    if hlen > 4096 or 12 + hlen > len(buf):
        raise FrameDecodeError(f"header length {hlen} does not fit a {len(buf)}-byte message")
    header = _parse_header(bytes(buf[12 : 12 + hlen]))
    w, h = header["width"], header["height"]
    depth_size = 2 if header["depth_encoding"] == "16UC1" else 4
    body = buf[12 + hlen :]
    expected = w * h * (3 + depth_size)
    if len(body) != expected:
        raise FrameDecodeError(f"{w}x{h} frame needs {expected} bytes of pixels, got {len(body)}")
    color = np.frombuffer(body, dtype=np.uint8, count=w * h * 3).reshape(h, w, 3).copy()
    if depth_size == 2:
        mm = np.frombuffer(body, dtype="<u2", offset=w * h * 3).reshape(h, w)
        depth = mm.astype(np.float32) / np.float32(1000.0)
        depth[mm == 0] = np.nan
    else:
        depth = np.frombuffer(body, dtype="<f4", offset=w * h * 3).reshape(h, w).astype(np.float32)
    intrinsics = CameraIntrinsics(w, h, header["fx"], header["fy"], header["cx"], header["cy"])
    return RGBDFrame(color, depth, intrinsics, stamp=header["stamp"], frame_id=header["frame_id"])


def _parse_header(raw: bytes) -> dict:
    try:
        header = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FrameDecodeError(f"header is not JSON: {exc}") from None
    if not isinstance(header, dict) or any(key not in header for key in _HEADER_KEYS):
        raise FrameDecodeError(f"header must be an object with keys {', '.join(_HEADER_KEYS)}")
    w, h = header["width"], header["height"]
    if not (isinstance(w, int) and isinstance(h, int) and w > 0 and h > 0 and w * h <= MAX_PIXELS):
        raise FrameDecodeError(f"bad image size {w!r}x{h!r}")
    if header["depth_encoding"] not in ("16UC1", "32FC1"):
        raise FrameDecodeError(f"unknown depth encoding {header['depth_encoding']!r}")
    for key in ("fx", "fy", "cx", "cy", "stamp"):
        if not isinstance(header[key], int | float) or not np.isfinite(header[key]):
            raise FrameDecodeError(f"header field {key} must be a finite number")
    if header["fx"] <= 0 or header["fy"] <= 0:
        raise FrameDecodeError("focal lengths must be positive")
    if not isinstance(header["frame_id"], str):
        raise FrameDecodeError("frame_id must be a string")
    return header
