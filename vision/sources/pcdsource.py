"""``pcd:PATH``: one organised PCL point-cloud file (vision.sources.pcd reads it) as a frame stream."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from vision.frame import RGBDFrame
from vision.sources.base import Source, SourceError
from vision.sources.pcd import PCDError, read_pcd


class PCDSource(Source):
    """The file's frame, ``repeat`` times (a static scene shown to a pipeline that wants a stream)."""

    def __init__(self, path: str | Path, repeat: int = 1, fps: float = 15.0) -> None:
        if repeat < 1:
            raise SourceError(f"{path}: repeat must be at least 1, got {repeat}")
        try:
            self.frame = read_pcd(path)
        except PCDError as exc:
            raise SourceError(str(exc)) from exc
        self.repeat, self.fps = repeat, fps

    def frames(self) -> Iterator[RGBDFrame]:
        for i in range(self.repeat):
            f = self.frame
            yield RGBDFrame(
                f.color.copy(), f.depth.copy(), f.intrinsics, i / self.fps, f.frame_id, dict(f.metadata)
            )
