"""Feature extraction while a showing's views are still being collected.

Why: with the ImageNet colour stream a view costs ~60 ms on 2 CPU cores, so extracting the 30 views
of a showing in one batch once the last one arrives would keep the user waiting ~2 s for "I finished
learning". Views arrive at a few per second, far slower than they can be extracted, so a worker
thread extracts them in small batches as they come and only the last batch remains after the last
view (docs/FEATURES.md measures it).
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from vision.features import FeatureExtractor, FeatureInput, FloatArray


class BackgroundExtraction:
    """The features of one collection's views, extracted on ``executor`` in batches of ``batch``."""

    def __init__(self, extractor: FeatureExtractor, executor: ThreadPoolExecutor, batch: int = 4) -> None:
        if batch < 1:
            raise ValueError(f"batch must be positive, got {batch}")
        self.extractor, self.executor, self.batch = extractor, executor, batch
        self._waiting: list[FeatureInput] = []
        self._futures: list[tuple[int, Future[FloatArray]]] = []
        self._lock = threading.Lock()

    def add(self, view: FeatureInput) -> None:
        """Queue one view; a full batch goes to the worker at once."""
        with self._lock:
            self._waiting.append(view)
            if len(self._waiting) >= self.batch:
                self._submit()

    def features(self, count: int) -> FloatArray:
        """``(count, dim)`` features of the first ``count`` views added (the rest is extracted here)."""
        with self._lock:
            self._submit()
            futures = list(self._futures)
        parts = [future.result() for _, future in futures]
        rows = np.concatenate(parts) if parts else np.zeros((0, self.extractor.dim), np.float32)
        if len(rows) < count:
            raise ValueError(f"{count} views asked for, only {len(rows)} were added")
        return rows[:count]

    def cancel(self) -> None:
        """Drop what has not started (a superseded or failed collection)."""
        with self._lock:
            self._waiting.clear()
            for _, future in self._futures:
                future.cancel()

    def _submit(self) -> None:
        if self._waiting:
            batch: Sequence[FeatureInput] = self._waiting
            self._waiting = []
            self._futures.append((len(batch), self.executor.submit(self.extractor, batch)))
