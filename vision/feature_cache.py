"""On-disk cache of raw view features, keyed by (view hash, backbone, weights hash).

Evaluations extract the same rendered views again and again with several backbones; a ResNet
forward pass costs tens of milliseconds per view on CPU, a cache hit well under one. Each entry is
one ``.npy`` file (``np.save`` with ``allow_pickle=False``, so a cache file can never execute code)
under ``ROOT/<backbone name>-<weights sha256[:16]>/<view hash[:2]>/<view hash>.npy``; writes go to
a temporary file first and are renamed into place, so a killed run leaves no torn entry.
"""

from __future__ import annotations

import logging
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vision.features import FeatureExtractor, FeatureInput, FloatArray

logger = logging.getLogger(__name__)


def default_cache_dir() -> Path:
    """``$APPRENTICE_CACHE/features`` or ``~/.cache/apprentice/features``."""
    root = os.environ.get("APPRENTICE_CACHE") or Path.home() / ".cache" / "apprentice"
    return Path(root) / "features"


@dataclass
class CacheStats:
    hits: int = 0
    misses: int = 0


class FeatureCache:
    """Raw features of views for one directory; standardisation is applied after the lookup."""

    def __init__(self, root: Path | str | None = None) -> None:
        self.root = Path(root) if root is not None else default_cache_dir()
        self.stats = CacheStats()

    def _path(self, extractor: FeatureExtractor, digest: str) -> Path:
        return self.root / f"{extractor.name}-{extractor.weights_sha256[:16]}" / digest[:2] / f"{digest}.npy"

    def extract_raw(self, extractor: FeatureExtractor, views: Sequence[FeatureInput]) -> FloatArray:
        """(n, dim) raw features: cached rows read back, the others extracted in one batch and stored."""
        out = np.zeros((len(views), extractor.dim), dtype=np.float32)
        paths = [self._path(extractor, view.digest()) for view in views]
        todo = []
        for i, path in enumerate(paths):
            row = self._read(path, extractor.dim)
            if row is None:
                todo.append(i)
            else:
                out[i] = row
        self.stats.hits += len(views) - len(todo)
        self.stats.misses += len(todo)
        if todo:
            fresh = extractor.extract_raw([views[i] for i in todo])
            for i, row in zip(todo, fresh, strict=True):
                out[i] = row
                self._write(paths[i], row)
        return out

    def __call__(self, extractor: FeatureExtractor, views: Sequence[FeatureInput]) -> FloatArray:
        """Standardised features, exactly what ``extractor(views)`` returns, through the cache."""
        return extractor.standardize(self.extract_raw(extractor, views))

    @staticmethod
    def _read(path: Path, dim: int) -> FloatArray | None:
        try:
            row = np.load(path, allow_pickle=False)
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            logger.warning("ignoring unreadable cache entry %s: %s", path, exc)
            return None
        if row.shape != (dim,) or row.dtype != np.float32:
            logger.warning("ignoring cache entry %s of shape %s %s", path, row.shape, row.dtype)
            return None
        return row

    @staticmethod
    def _write(path: Path, row: FloatArray) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                np.save(f, np.ascontiguousarray(row, dtype=np.float32), allow_pickle=False)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
