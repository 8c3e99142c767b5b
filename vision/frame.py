"""The RGB-D frame every source produces and every consumer reads, and its binary encoding.

A frame is organised: pixel (v, u) of the colour image, of the depth map and of the point
cloud refer to the same ray, so masks computed on 3-D points index the images directly.

Wire encoding (used on ``camera/rgbd`` and in recordings; see docs/PROTOCOL.md)::

    magic   8 bytes  b"APRGBD01"
    hlen    uint32 little-endian, length of the JSON header
    header  UTF-8 JSON: width, height, fx, fy, cx, cy, stamp, frame_id, depth_encoding,
            and optionally color_encoding (default "rgb8") with color_bytes
    colour  height*width*3 bytes, RGB8, row-major                      ("rgb8", the default)
            or color_bytes bytes of a baseline JPEG                     ("jpeg")
    depth   height*width*2 bytes uint16 LE millimetres, 0 = missing   ("16UC1", the default)
            or height*width*4 bytes float32 LE metres, NaN = missing  ("32FC1")
            or a 16-bit greyscale PNG of the 16UC1 millimetres        ("png", lossless)

The encoding is plain bytes (never pickle), so any language can read it. The compressed forms are
those of ROS's compressed image transports (JPEG colour, PNG depth): a 320x240 frame shrinks from
384 KB to ~75 KB, for links with little bandwidth and for recordings small enough to ship.
"""

from __future__ import annotations

import io
import json
import struct
import warnings
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from PIL import Image

MAGIC = b"APRGBD01"
MAX_PIXELS = 4096 * 4096
DepthEncoding = Literal["16UC1", "32FC1", "png"]
ColorEncoding = Literal["rgb8", "jpeg"]
DEPTH_ENCODINGS = ("16UC1", "32FC1", "png")
COLOR_ENCODINGS = ("rgb8", "jpeg")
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


@dataclass(frozen=True)
class FrameEncoding:
    """How a frame goes on the wire: raw (the default, fastest) or compressed (JPEG colour, PNG depth)."""

    color: ColorEncoding = "rgb8"
    depth: DepthEncoding = "16UC1"
    jpeg_quality: int = 90

    def __post_init__(self) -> None:
        if self.color not in COLOR_ENCODINGS or self.depth not in DEPTH_ENCODINGS:
            raise ValueError(f"unknown frame encoding {self.color!r}/{self.depth!r}")
        if not 1 <= self.jpeg_quality <= 95:
            raise ValueError(f"jpeg_quality must be 1..95, got {self.jpeg_quality}")

    @classmethod
    def compressed(cls, jpeg_quality: int = 90) -> FrameEncoding:
        return cls("jpeg", "png", jpeg_quality)


def encode_frame(frame: RGBDFrame, encoding: FrameEncoding | DepthEncoding = "16UC1") -> bytes:
    """Serialise a frame to the wire encoding described in the module docstring."""
    if isinstance(encoding, str):
        encoding = FrameEncoding(depth=encoding)
    k = frame.intrinsics
    header: dict[str, object] = {
        "width": k.width,
        "height": k.height,
        "fx": k.fx,
        "fy": k.fy,
        "cx": k.cx,
        "cy": k.cy,
        "stamp": frame.stamp,
        "frame_id": frame.frame_id,
        "depth_encoding": encoding.depth,
    }
    if encoding.color == "jpeg":
        color_bytes = _save(Image.fromarray(frame.color), "JPEG", quality=encoding.jpeg_quality)
        header.update(color_encoding="jpeg", color_bytes=len(color_bytes))
    else:
        color_bytes = frame.color.tobytes()
    if encoding.depth == "32FC1":
        depth_bytes = frame.depth.astype("<f4").tobytes()
    else:
        mm = np.nan_to_num(frame.depth * np.float32(1000.0), nan=0.0)
        millimetres = np.clip(np.rint(mm), 0, 65535).astype("<u2")
        depth_bytes = millimetres.tobytes() if encoding.depth == "16UC1" else _save_png16(millimetres)
    head = json.dumps(header).encode()
    return b"".join([MAGIC, struct.pack("<I", len(head)), head, color_bytes, depth_bytes])


def decode_header(data: bytes | bytearray | memoryview) -> dict[str, Any]:
    """The validated JSON header of an encoded frame, without decoding its pixels (stamps, sizes)."""
    return _split(memoryview(data))[0]


def decode_frame(data: bytes | bytearray | memoryview) -> RGBDFrame:
    """Parse the wire encoding; raises FrameDecodeError naming what is wrong."""
    header, body = _split(memoryview(data))
    w, h = header["width"], header["height"]
    color_size = header["color_bytes"] if header["color_encoding"] == "jpeg" else w * h * 3
    if color_size > len(body):
        raise FrameDecodeError(f"colour needs {color_size} bytes, the message has {len(body)}")
    color = _decode_color(body[:color_size], header["color_encoding"], w, h)
    depth = _decode_depth(body[color_size:], header["depth_encoding"], w, h)
    intrinsics = CameraIntrinsics(w, h, header["fx"], header["fy"], header["cx"], header["cy"])
    return RGBDFrame(color, depth, intrinsics, stamp=header["stamp"], frame_id=header["frame_id"])


def downscale(frame: RGBDFrame, factor: int) -> RGBDFrame:
    """The frame at 1/``factor`` of its width and height, as a camera's lower-resolution mode gives it.

    Depth keeps every ``factor``-th pixel (averaging across an object's edge would invent points
    between the object and the table); colour is the mean of each block, which suppresses the
    aliasing a subsample would leave. The intrinsics follow the depth pixels, so the points stay
    exact; colour is offset by (factor - 1) / 2 original pixels, a quarter pixel at factor 2."""
    if factor == 1:
        return frame
    k = frame.intrinsics
    if factor < 1 or k.width % factor or k.height % factor:
        raise ValueError(f"cannot downscale {k.width}x{k.height} by {factor}")
    color = np.asarray(Image.fromarray(frame.color).reduce(factor), dtype=np.uint8)
    depth = np.ascontiguousarray(frame.depth[::factor, ::factor])
    small = CameraIntrinsics(
        k.width // factor, k.height // factor, k.fx / factor, k.fy / factor, k.cx / factor, k.cy / factor
    )
    return RGBDFrame(color, depth, small, frame.stamp, frame.frame_id, dict(frame.metadata))


def _split(buf: memoryview) -> tuple[dict[str, Any], memoryview]:
    if len(buf) < 12 or bytes(buf[:8]) != MAGIC:
        raise FrameDecodeError("not an RGB-D frame (bad magic)")
    (hlen,) = struct.unpack("<I", buf[8:12])
    if hlen > 4096 or 12 + hlen > len(buf):
        raise FrameDecodeError(f"header length {hlen} does not fit a {len(buf)}-byte message")
    return _parse_header(bytes(buf[12 : 12 + hlen])), buf[12 + hlen :]


def _save(image: Image.Image, fmt: str, **options: object) -> bytes:
    out = io.BytesIO()
    image.save(out, format=fmt, **options)
    return out.getvalue()


def _save_png16(millimetres: npt.NDArray[np.uint16]) -> bytes:
    return _save(Image.fromarray(millimetres.astype(np.uint16)), "PNG", compress_level=6)


def _open_image(data: memoryview, what: str, w: int, h: int) -> Image.Image:
    """Open a compressed image, checking its size before decoding (no decompression bombs)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            image = Image.open(io.BytesIO(bytes(data)))
            if image.size != (w, h):
                raise FrameDecodeError(f"{what} is {image.size[0]}x{image.size[1]}, the header says {w}x{h}")
            image.load()
    except FrameDecodeError:
        raise
    except (OSError, ValueError, SyntaxError, Image.DecompressionBombWarning) as exc:
        raise FrameDecodeError(f"{what} does not decode: {exc}") from None
    return image


def _decode_color(data: memoryview, encoding: str, w: int, h: int) -> npt.NDArray[np.uint8]:
    if encoding == "rgb8":
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3).copy()
    image = _open_image(data, "JPEG colour", w, h)
    if image.format != "JPEG":
        raise FrameDecodeError(f"colour is {image.format}, the header says JPEG")
    return np.asarray(image.convert("RGB"), dtype=np.uint8)


def _decode_depth(data: memoryview, encoding: str, w: int, h: int) -> npt.NDArray[np.float32]:
    if encoding == "png":
        image = _open_image(data, "PNG depth", w, h)
        if image.format != "PNG" or image.mode not in ("I;16", "I"):
            raise FrameDecodeError(f"depth is a {image.format} {image.mode} image, expected 16-bit PNG")
        mm = np.asarray(image).astype(np.uint16)
    else:
        expected = w * h * (2 if encoding == "16UC1" else 4)
        if len(data) != expected:
            raise FrameDecodeError(f"{w}x{h} {encoding} depth needs {expected} bytes, got {len(data)}")
        if encoding == "32FC1":
            return np.frombuffer(data, dtype="<f4").reshape(h, w).astype(np.float32)
        mm = np.frombuffer(data, dtype="<u2").reshape(h, w)
    depth = mm.astype(np.float32) / np.float32(1000.0)
    depth[mm == 0] = np.nan
    return depth


def _parse_header(raw: bytes) -> dict[str, Any]:
    try:
        header = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FrameDecodeError(f"header is not JSON: {exc}") from None
    if not isinstance(header, dict) or any(key not in header for key in _HEADER_KEYS):
        raise FrameDecodeError(f"header must be an object with keys {', '.join(_HEADER_KEYS)}")
    w, h = header["width"], header["height"]
    if not (isinstance(w, int) and isinstance(h, int) and w > 0 and h > 0 and w * h <= MAX_PIXELS):
        raise FrameDecodeError(f"bad image size {w!r}x{h!r}")
    if header["depth_encoding"] not in DEPTH_ENCODINGS:
        raise FrameDecodeError(f"unknown depth encoding {header['depth_encoding']!r}")
    header.setdefault("color_encoding", "rgb8")
    if header["color_encoding"] not in COLOR_ENCODINGS:
        raise FrameDecodeError(f"unknown colour encoding {header['color_encoding']!r}")
    if header["color_encoding"] == "jpeg":
        size = header.get("color_bytes")
        if isinstance(size, bool) or not isinstance(size, int) or size <= 0:
            raise FrameDecodeError("a JPEG colour needs a positive integer color_bytes")
    for key in ("fx", "fy", "cx", "cy", "stamp"):
        if not isinstance(header[key], int | float) or not np.isfinite(header[key]):
            raise FrameDecodeError(f"header field {key} must be a finite number")
    if header["fx"] <= 0 or header["fy"] <= 0:
        raise FrameDecodeError("focal lengths must be positive")
    if not isinstance(header["frame_id"], str):
        raise FrameDecodeError("frame_id must be a string")
    return header
