"""``replay:FILE.mcap``: the frames of a recorded session (vision.recording), in recorded order."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

from vision.frame import RGBDFrame
from vision.recording import RecordingError, SessionReader
from vision.sources.base import Source, SourceError


class ReplaySource(Source):
    """Streams frames from an MCAP recording; corrupt frames are skipped with a warning unless strict."""

    def __init__(self, path: str | Path, strict: bool = False, loop: bool = False) -> None:
        try:
            self.reader = SessionReader(path, strict=strict)
        except RecordingError as exc:
            raise SourceError(str(exc)) from None
        self.loop = loop

    def frames(self) -> Iterator[RGBDFrame]:
        while True:
            count = 0
            try:
                for frame in self.reader.frames():
                    count += 1
                    yield frame
            except RecordingError as exc:
                raise SourceError(str(exc)) from None
            if not self.loop or count == 0:
                return
