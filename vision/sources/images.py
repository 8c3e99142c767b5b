"""``images:DIR``: depth + colour image pairs from a folder, with the camera's intrinsics.

A frame is ``NAME_color.png`` (or .jpg) with ``NAME_depth.png`` (16-bit, millimetres by default, 0 =
missing) or ``NAME_depth.npy`` (float32 metres, NaN or 0 = missing), taken in sorted NAME order; an
optional ``NAME_mask.png`` and ``NAME_hand.png`` become ``metadata["mask"]`` and ``["hand_mask"]``,
and a corpus folder's ``showing.json`` adds each frame's ground truth (category, instance, session,
pose, ...). Intrinsics come from the ``intrinsics``
option, else ``DIR/intrinsics.json`` (``width height fx fy cx cy``). The corpus generator writes this
layout, so ``images:CORPUS/mug/1/1`` replays a generated showing.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, UnidentifiedImageError

from vision.frame import CameraIntrinsics, RGBDFrame
from vision.sources.base import Source, SourceError

log = logging.getLogger(__name__)
_COLOR_SUFFIXES = ("_color.png", "_color.jpg", "_color.jpeg")


class ImageDirSource(Source):
    """Frames from image pairs in a folder; a pair that cannot be read is skipped with a warning."""

    def __init__(
        self,
        folder: str | Path,
        intrinsics: CameraIntrinsics | dict[str, Any] | None = None,
        depth_scale: float = 0.001,
        fps: float = 15.0,
        strict: bool = False,
    ) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise SourceError(f"{self.folder}: no such folder")
        self.intrinsics = self._intrinsics(intrinsics)
        self.depth_scale, self.fps, self.strict = depth_scale, fps, strict
        self.pairs = self._pairs()
        if not self.pairs:
            raise SourceError(f"{self.folder}: no NAME_color.png with NAME_depth.png/.npy pairs")
        self.truth = self._truth()

    def _intrinsics(self, given: CameraIntrinsics | dict[str, Any] | None) -> CameraIntrinsics:
        if isinstance(given, CameraIntrinsics):
            return given
        path = self.folder / "intrinsics.json"
        try:
            spec = given if given is not None else json.loads(path.read_text())
            return CameraIntrinsics(
                int(spec["width"]), int(spec["height"]),
                float(spec["fx"]), float(spec["fy"]), float(spec["cx"]), float(spec["cy"]),
            )  # fmt: skip
        except FileNotFoundError:
            raise SourceError(
                f"{path}: missing; pass intrinsics= or write width/height/fx/fy/cx/cy"
            ) from None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SourceError(f"{path}: bad intrinsics ({type(exc).__name__}: {exc})") from None

    def _truth(self) -> dict[str, dict[str, Any]]:
        """Per-frame ground truth of a generated showing, keyed by NAME (empty for other folders)."""
        path = self.folder / "showing.json"
        if not path.exists():
            return {}
        try:
            doc = json.loads(path.read_text())
            common = {k: doc[k] for k in ("category", "instance", "session")}
            out = {}
            for record in doc["frames"]:
                extra = {k: v for k, v in record.items() if k not in ("index", "stamp")}
                extra["pose"] = np.asarray(extra["pose"], dtype=np.float64)
                out[f"{int(record['index']):03d}"] = {**common, **extra, "frame_index": int(record["index"])}
            return out
        except (OSError, ValueError, KeyError, TypeError) as exc:
            log.warning("%s: ground truth unreadable (%s); frames come without it", path, exc)
            return {}

    def _pairs(self) -> list[tuple[Path, Path]]:
        pairs = []
        for color in sorted(self.folder.iterdir()):
            suffix = next((s for s in _COLOR_SUFFIXES if color.name.endswith(s)), None)
            if suffix is None:
                continue
            stem = color.name[: -len(suffix)]
            depth = next(
                (
                    p
                    for p in (self.folder / f"{stem}_depth.png", self.folder / f"{stem}_depth.npy")
                    if p.exists()
                ),
                None,
            )
            if depth is None:
                log.warning("%s: no depth image for %s; skipped", self.folder, color.name)
                continue
            pairs.append((color, depth))
        return pairs

    def frames(self) -> Iterator[RGBDFrame]:
        for i, (color_path, depth_path) in enumerate(self.pairs):
            try:
                yield self._frame(i, color_path, depth_path)
            except SourceError as exc:
                if self.strict:
                    raise
                log.warning("%s; skipped", exc)

    def _frame(self, i: int, color_path: Path, depth_path: Path) -> RGBDFrame:
        k = self.intrinsics
        color = _read_image(color_path)
        if color.ndim == 2:
            color = np.repeat(color[:, :, None], 3, axis=2)
        color = color[:, :, :3].astype(np.uint8)
        depth = self._depth(depth_path)
        for path, arr in ((color_path, color), (depth_path, depth)):
            if arr.shape[:2] != (k.height, k.width):
                raise SourceError(
                    f"{path}: image is {arr.shape[1]}x{arr.shape[0]}, intrinsics say {k.width}x{k.height}"
                )
        stem = color_path.name.split("_color")[0]
        metadata: dict[str, object] = {"source": str(color_path), **self.truth.get(stem, {})}
        for key, suffix in (("mask", "_mask.png"), ("hand_mask", "_hand.png")):
            mask_path = color_path.with_name(stem + suffix)
            if mask_path.exists():
                metadata[key] = _read_image(mask_path) > 127
        return RGBDFrame(
            np.ascontiguousarray(color),
            depth,
            k,
            stamp=i / self.fps,
            frame_id=self.folder.name,
            metadata=metadata,
        )

    def _depth(self, path: Path) -> np.ndarray:
        if path.suffix == ".npy":
            try:
                raw = np.load(path, allow_pickle=False)
            except (OSError, ValueError) as exc:
                raise SourceError(f"{path}: not a NumPy array file ({exc})") from None
            depth = raw.astype(np.float32)
        else:
            raw = _read_image(path)
            if raw.ndim != 2 or raw.dtype not in (np.uint16, np.int32, np.uint8):
                raise SourceError(
                    f"{path}: depth PNG must be single-channel 16-bit, got {raw.dtype} {raw.shape}"
                )
            # divide (as vision.frame's 16UC1 decoder does) so millimetres give the same float32 metres
            depth = raw.astype(np.float32) / np.float32(1.0 / self.depth_scale)
        if depth.ndim != 2:
            raise SourceError(f"{path}: depth must be a 2-D array, got shape {depth.shape}")
        depth[~np.isfinite(depth) | (depth <= 0)] = np.nan
        return depth


def _read_image(path: Path) -> np.ndarray:
    try:
        with Image.open(path) as im:
            return np.asarray(im)
    except (OSError, UnidentifiedImageError) as exc:
        raise SourceError(f"{path}: cannot read image ({exc})") from None
