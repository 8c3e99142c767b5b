"""The interface every RGB-D source implements, and its error type."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from types import TracebackType

from vision.frame import RGBDFrame


class SourceError(ValueError):
    """A source cannot be opened or read; the message names the file (or device) and the problem."""


class Source(ABC):
    """A stream of organised RGB-D frames: iterate :meth:`frames`, then :meth:`close` (or use ``with``)."""

    @abstractmethod
    def frames(self) -> Iterator[RGBDFrame]:
        """Frames in capture order; a finite source stops, a camera runs until closed."""

    def close(self) -> None:  # noqa: B027 - optional hook: most sources hold nothing to release
        """Release files or devices; safe to call twice."""

    def __iter__(self) -> Iterator[RGBDFrame]:
        return self.frames()

    def __enter__(self) -> Source:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
