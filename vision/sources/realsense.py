"""``realsense[:SERIAL]``: a live Intel RealSense camera through ``pyrealsense2`` (optional extra).

Depth is aligned to the colour stream, so the frame is organised in colour pixels; intrinsics come
from the colour stream's calibration. Install with ``pip install apprentice[realsense]``.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from typing import Any

import numpy as np

from vision.frame import CameraIntrinsics, RGBDFrame
from vision.sources.base import Source, SourceError

MISSING = "the realsense source needs pyrealsense2: pip install 'apprentice[realsense]' (or pyrealsense2)"


class RealSenseSource(Source):
    """Streams aligned colour + depth at ``width`` x ``height`` and ``fps`` until closed."""

    def __init__(self, serial: str = "", width: int = 640, height: int = 480, fps: int = 15) -> None:
        try:
            rs: Any = importlib.import_module("pyrealsense2")
        except ImportError:
            raise SourceError(MISSING) from None
        self._rs = rs
        config = rs.config()
        if serial:
            config.enable_device(serial)
        config.enable_stream(rs.stream.color, width, height, rs.format.rgb8, fps)
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, fps)
        self._pipeline = rs.pipeline()
        try:
            profile = self._pipeline.start(config)
        except RuntimeError as exc:
            raise SourceError(
                f"realsense{':' + serial if serial else ''}: cannot start the camera ({exc})"
            ) from None
        self._scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        stream = profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics()
        self.intrinsics = CameraIntrinsics(
            stream.width, stream.height, stream.fx, stream.fy, stream.ppx, stream.ppy
        )
        self._align = rs.align(rs.stream.color)
        self._running = True

    def frames(self) -> Iterator[RGBDFrame]:
        while self._running:
            try:
                frames = self._align.process(self._pipeline.wait_for_frames())
            except RuntimeError as exc:
                raise SourceError(f"realsense: lost the camera ({exc})") from None
            color, depth = frames.get_color_frame(), frames.get_depth_frame()
            if not color or not depth:
                continue
            raw = np.asanyarray(depth.get_data())
            z = raw.astype(np.float32) * np.float32(self._scale)
            z[raw == 0] = np.nan
            rgb = np.ascontiguousarray(np.asanyarray(color.get_data()), dtype=np.uint8)
            yield RGBDFrame(
                rgb, z, self.intrinsics, stamp=color.get_timestamp() / 1000.0, frame_id="realsense"
            )

    def close(self) -> None:
        if self._running:
            self._running = False
            self._pipeline.stop()
