"""``rosbag:PATH``: colour + aligned depth + CameraInfo from a ROS 1 ``.bag`` or ROS 2 bag folder.

Read with the ``rosbags`` package (no ROS installation needed), so a session recorded on a Tiago, an
ARI or any ROS robot replays here. Topic names are options; the defaults are the RealSense ROS
driver's (a Tiago's Xtion publishes ``/xtion/rgb/image_raw``, ``/xtion/depth_registered/image_raw``
and ``/xtion/rgb/camera_info``). Colour and depth are paired by header stamp (nearest within
``tolerance`` seconds, like message_filters' ApproximateTime), streaming in bag order.

Supported encodings: colour ``rgb8 bgr8 rgba8 bgra8 mono8`` or ``CompressedImage`` (jpeg/png); depth
``16UC1``/``mono16`` (millimetres), ``32FC1`` (metres) or ``16UC1; compressedDepth``. A message that
cannot be used (other encoding, size mismatch, truncated data) is skipped with a warning; a bag
without the named topics is an error that lists the topics it has.
"""

from __future__ import annotations

import io
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, UnidentifiedImageError

from vision.frame import CameraIntrinsics, RGBDFrame
from vision.sources.base import Source, SourceError

log = logging.getLogger(__name__)
IMAGE = "sensor_msgs/msg/Image"
INFO = "sensor_msgs/msg/CameraInfo"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
_CHANNELS = {
    "rgb8": (3, False),
    "bgr8": (3, True),
    "rgba8": (4, False),
    "bgra8": (4, True),
    "mono8": (1, False),
}


class RosbagSource(Source):
    """Frames from a bag's colour, depth and camera-info topics."""

    def __init__(
        self,
        path: str | Path,
        color_topic: str = "/camera/color/image_raw",
        depth_topic: str = "/camera/aligned_depth_to_color/image_raw",
        info_topic: str = "/camera/color/camera_info",
        intrinsics: CameraIntrinsics | None = None,
        tolerance: float = 0.02,
    ) -> None:
        from rosbags.highlevel import AnyReader

        self.path = Path(path)
        self.topics = {"color": color_topic, "depth": depth_topic, "info": info_topic}
        self.intrinsics, self.tolerance = intrinsics, tolerance
        try:
            self.reader = AnyReader([self.path])
            self.reader.open()
            self._open = True
        except Exception as exc:  # rosbags raises its own hierarchy, and OSError/KeyError on bad files
            raise SourceError(f"{self.path}: not a readable ROS bag ({type(exc).__name__}: {exc})") from None
        have = {c.topic: c.msgtype for c in self.reader.connections}
        images = (IMAGE, COMPRESSED)
        need = {"color": images, "depth": images} | ({} if intrinsics else {"info": (INFO,)})
        for role, msgtypes in need.items():
            topic = self.topics[role]
            if have.get(topic) not in msgtypes:
                self.close()
                listing = ", ".join(f"{t} ({m})" for t, m in sorted(have.items())) or "none"
                expected = " or ".join(msgtypes)
                problem = "is missing" if topic not in have else f"is {have[topic]}, not {expected}"
                raise SourceError(
                    f"{self.path}: {role} topic {topic!r} {problem}; the bag has: {listing}"
                    f" (pass {role}_topic=...{' or intrinsics=...' if role == 'info' else ''})"
                )

    def frames(self) -> Iterator[RGBDFrame]:
        wanted = set(self.topics.values())
        connections = [c for c in self.reader.connections if c.topic in wanted]
        pending: dict[str, tuple[float, Any]] = {}
        for connection, _t, raw in self.reader.messages(connections=connections):
            try:
                msg = self.reader.deserialize(raw, connection.msgtype)
            except Exception as exc:  # a corrupt message: rosbags raises various errors
                log.warning("%s: %s: undecodable message skipped (%s)", self.path, connection.topic, exc)
                continue
            if connection.topic == self.topics["info"]:
                self.intrinsics = self._info(msg) or self.intrinsics
                continue
            role = "color" if connection.topic == self.topics["color"] else "depth"
            pending[role] = (_stamp(msg), msg)
            frame = self._pair(pending)
            if frame is not None:
                yield frame

    def _pair(self, pending: dict[str, tuple[float, Any]]) -> RGBDFrame | None:
        if "color" not in pending or "depth" not in pending:
            return None
        (tc, color), (td, depth) = pending["color"], pending["depth"]
        if abs(tc - td) > self.tolerance:
            pending.pop("color" if tc < td else "depth")  # the older one will find no partner
            return None
        pending.clear()
        if self.intrinsics is None:
            log.warning("%s: frame at %.3f s before any camera info; skipped", self.path, tc)
            return None
        try:
            rgb, z = _color(color), _depth(depth)
        except ValueError as exc:
            log.warning("%s: frame at %.3f s skipped: %s", self.path, tc, exc)
            return None
        k = self.intrinsics
        if rgb.shape[:2] != (k.height, k.width) or z.shape != (k.height, k.width):
            log.warning("%s: frame at %.3f s skipped: colour %s / depth %s do not match %dx%d intrinsics",
                        self.path, tc, rgb.shape[:2], z.shape, k.width, k.height)  # fmt: skip
            return None
        frame_id = str(getattr(color.header, "frame_id", "camera")) or "camera"
        return RGBDFrame(rgb, z, k, stamp=tc, frame_id=frame_id, metadata={"source": str(self.path)})

    def _info(self, msg: Any) -> CameraIntrinsics | None:
        k = np.asarray(getattr(msg, "k", getattr(msg, "K", [])), dtype=np.float64)
        if k.size != 9 or k[0] <= 0 or k[4] <= 0 or msg.width <= 0 or msg.height <= 0:
            log.warning("%s: camera info without a usable K matrix; ignored", self.path)
            return None
        return CameraIntrinsics(
            int(msg.width), int(msg.height), float(k[0]), float(k[4]), float(k[2]), float(k[5])
        )

    def close(self) -> None:
        if self._open:
            self._open = False
            self.reader.close()


def _stamp(msg: Any) -> float:
    stamp = msg.header.stamp
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def _rows(msg: Any, bytes_per_pixel: int) -> np.ndarray:
    """The image bytes as (height, width * bytes_per_pixel), dropping row padding."""
    data = np.asarray(msg.data, dtype=np.uint8)
    row = msg.width * bytes_per_pixel
    if msg.step < row or data.size < msg.step * msg.height:
        raise ValueError(f"{msg.encoding} image {msg.width}x{msg.height}: {data.size} bytes, step {msg.step}")
    return data[: msg.step * msg.height].reshape(msg.height, msg.step)[:, :row]


def _decompress(data: Any, what: str) -> np.ndarray:
    try:
        with Image.open(io.BytesIO(bytes(np.asarray(data, dtype=np.uint8)))) as im:
            return np.asarray(im)
    except (OSError, UnidentifiedImageError) as exc:
        raise ValueError(f"compressed {what} image does not decode ({exc})") from None


def _color(msg: Any) -> np.ndarray:
    if hasattr(msg, "format"):  # sensor_msgs/CompressedImage (jpeg/png, image_transport "compressed")
        img = _decompress(msg.data, "colour")
        if img.ndim == 2:
            img = np.repeat(img[:, :, None], 3, axis=2)
        return np.ascontiguousarray(img[:, :, :3])  # JPEG/PNG hold true colours whatever the source order
    if msg.encoding not in _CHANNELS:
        raise ValueError(f"colour encoding {msg.encoding!r} not supported (use {', '.join(_CHANNELS)})")
    channels, bgr = _CHANNELS[msg.encoding]
    img = _rows(msg, channels).reshape(msg.height, msg.width, channels)
    if channels == 1:
        img = np.repeat(img, 3, axis=2)
    img = img[:, :, :3]
    return np.ascontiguousarray(img[:, :, ::-1] if bgr else img)


def _depth(msg: Any) -> np.ndarray:
    if hasattr(msg, "format"):  # compressedDepth: a 12-byte config header, then a 16-bit PNG of mm
        if "16UC1" not in msg.format or "compressedDepth" not in msg.format:
            raise ValueError(
                f"compressed depth format {msg.format!r} not supported (use 16UC1 compressedDepth)"
            )
        mm = _decompress(np.asarray(msg.data, dtype=np.uint8)[12:], "depth").astype(np.uint16)
        depth = mm.astype(np.float32) / np.float32(1000.0)
        depth[mm == 0] = np.nan
        return depth
    order = ">" if msg.is_bigendian else "<"
    if msg.encoding in ("16UC1", "mono16"):
        mm = _rows(msg, 2).copy().view(f"{order}u2").reshape(msg.height, msg.width)
        depth = mm.astype(np.float32) / np.float32(1000.0)
        depth[mm == 0] = np.nan
    elif msg.encoding == "32FC1":
        depth = _rows(msg, 4).copy().view(f"{order}f4").reshape(msg.height, msg.width).astype(np.float32)
        depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
    else:
        raise ValueError(f"depth encoding {msg.encoding!r} not supported (use 16UC1 or 32FC1)")
    return depth
