"""``images:DIR``: depth + colour image pairs from a folder, with the camera's intrinsics.

A frame is ``NAME_color.png`` (or .jpg) with ``NAME_depth.png`` (16-bit, millimetres by default, 0 =
missing) or ``NAME_depth.npy`` (float32 metres, NaN or 0 = missing), taken in sorted NAME order; an
optional ``NAME_mask.png`` and ``NAME_hand.png`` become ``metadata["mask"]`` and ``["hand_mask"]``,
and a corpus folder's ``showing.json`` adds each frame's ground truth (category, instance, session,
pose, ...). Intrinsics come from the ``intrinsics``
option, else ``DIR/intrinsics.json`` (``width height fx fy cx cy``). The corpus generator writes this
layout, so ``images:CORPUS/mug/1/1`` replays a generated showing.

The second half reads *object views* for the evaluation (``apprentice eval PROTOCOL --data
images:DIR``): ``DIR/<category>/<instance>/<view>.png`` or COIL-100's flat ``objN__ANGLE.png``, each
view cut into the pipeline's own crops, as a lab evaluates on objects it captured itself.
"""

from __future__ import annotations

import json
import logging
import re
import stat
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from PIL import Image, UnidentifiedImageError
from scipy import ndimage

from vision.features import FeatureInput
from vision.frame import CameraIntrinsics, RGBDFrame
from vision.sources.base import Source, SourceError

if TYPE_CHECKING:
    from vision.backbone import ViewSet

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


# ------------------------------------------------------------------ object views for the evaluation


class ViewFolderError(SourceError):
    """A folder of object views that cannot be evaluated (layout, limits, unreadable files)."""


MAX_VIEW_FILE_BYTES = 32 * 1024 * 1024
"""Per image file: a view is a crop, far below this; a larger file is refused, not decoded."""
MAX_VIEW_FILES = 200_000
MAX_VIEW_PIXELS = 4096 * 4096
VIEW_SESSIONS = 4
"""A showing's views are split into this many consecutive parts (a turntable's quarter turns), which
the protocols use as sessions: one part is held out while the others are taught."""
BACKGROUND_LEVEL = 24
"""Without a mask or depth, pixels this much brighter (max over RGB) than the border are the object
(COIL's black turntable is ~30)."""
_COIL = re.compile(r"^(obj\d+)__(\d+)\.png$")


@dataclass(frozen=True)
class ViewFile:
    """One view on disk: its colour PNG, optional 16-bit depth (mm) and mask, and where it belongs."""

    color: Path
    category: str
    instance: str
    order: float
    depth: Path | None = None
    mask: Path | None = None


def read_view_folder(
    root: str | Path, categories: Collection[str] | None = None, log_every: int = 0
) -> ViewSet:
    """The preprocessed views of ``DIR/<category>/<instance>/<view>.png`` or COIL's ``objN__ANGLE.png``.

    Each view becomes the pipeline's own 224x224 crops (vision.preprocess.make_view): with
    ``<view>.depth.png`` its normals come from the depth (the head camera's field of view assumed),
    otherwise the object is taken as a flat surface facing the camera (a flat normals crop, marked
    ``depth_measured=False``: the default extractor then uses the colour stream alone). The mask is
    ``<view>.mask.png``, else the valid depth, else the pixels brighter than ``BACKGROUND_LEVEL``.
    ``categories`` keeps only those (an unknown name is an error: a typo should not evaluate nothing).
    """
    from vision.backbone import ViewSet

    files = list_view_files(Path(root))
    if categories is not None:
        missing = sorted(set(categories) - {f.category for f in files})
        if missing:
            raise ViewFolderError(f"{root}: no views of {', '.join(missing)}")
        files = [f for f in files if f.category in set(categories)]
    views = ViewSet()
    for n, (key, group) in enumerate(_by_showing(files).items(), start=1):
        group.sort(key=lambda f: (f.order, f.color.name))
        for i, file in enumerate(group):
            session = str(1 + i * VIEW_SESSIONS // len(group))
            views.extend([load_object_view(file)], file.category, key, session)
        if log_every and n % log_every == 0:
            log.info("read %d showings of %s", n, root)
    return views


def list_view_files(root: Path) -> list[ViewFile]:
    """Every colour view under ``root`` in one of the two layouts; regular files only, size-capped."""
    if not root.is_dir():
        raise ViewFolderError(f"{root}: no such folder")
    flat = [p for p in root.iterdir() if _COIL.match(p.name)]
    files = _coil_files(flat) if flat else _nested_files(root)
    if not files:
        raise ViewFolderError(
            f"{root}: no views: expected DIR/<category>/<instance>/<view>.png or COIL's objN__ANGLE.png"
        )
    if len(files) > MAX_VIEW_FILES:
        raise ViewFolderError(f"{root}: {len(files)} views, more than the limit of {MAX_VIEW_FILES}")
    return files


def _coil_files(paths: list[Path]) -> list[ViewFile]:
    out = []
    for path in paths:
        match = _COIL.match(path.name)
        if match and _regular(path):
            out.append(ViewFile(path, match.group(1), match.group(1), float(match.group(2))))
    return out


def _nested_files(root: Path) -> list[ViewFile]:
    out = []
    for category in sorted(p for p in root.iterdir() if p.is_dir() and not p.is_symlink()):
        for instance in sorted(p for p in category.iterdir() if p.is_dir() and not p.is_symlink()):
            for path in sorted(instance.glob("*.png")):
                if path.name.endswith((".depth.png", ".mask.png")) or not _regular(path):
                    continue
                depth, mask = path.with_suffix(".depth.png"), path.with_suffix(".mask.png")
                out.append(
                    ViewFile(
                        path,
                        category.name,
                        instance.name,
                        0.0,
                        depth if _regular(depth) else None,
                        mask if _regular(mask) else None,
                    )
                )
    return out


def _regular(path: Path) -> bool:
    """A regular file (no link, device or fifo) within the size limit; a bigger one is an error."""
    try:
        info = path.lstat()
    except OSError:
        return False
    if not stat.S_ISREG(info.st_mode):
        return False
    if info.st_size > MAX_VIEW_FILE_BYTES:
        raise ViewFolderError(f"{path}: {info.st_size} bytes, over the {MAX_VIEW_FILE_BYTES} byte limit")
    return True


def _by_showing(files: list[ViewFile]) -> dict[str, list[ViewFile]]:
    groups: dict[str, list[ViewFile]] = {}
    for file in files:
        groups.setdefault(f"{file.category}/{file.instance}", []).append(file)
    return groups


def load_object_view(file: ViewFile) -> FeatureInput:
    """One view file as the crops the feature extractors read (see :func:`read_view_folder`)."""
    from vision.backbone import object_extents
    from vision.preprocess import PreprocessConfig, make_view

    color = _view_image(file.color)
    if color.ndim == 2:
        color = np.repeat(color[:, :, None], 3, axis=2)
    if color.ndim != 3 or color.shape[2] < 3 or color.dtype != np.uint8:
        raise ViewFolderError(f"{file.color}: expected an 8-bit RGB image, got {color.dtype} {color.shape}")
    color = np.ascontiguousarray(color[:, :, :3])
    h, w = color.shape[:2]
    depth = _view_depth(file.depth, (h, w)) if file.depth else None
    mask = _view_mask(file, color, depth)
    if depth is None:
        depth = np.where(mask, np.float32(1.0), np.float32(np.nan)).astype(np.float32)
    frame = RGBDFrame(color, depth, _view_intrinsics(w, h), frame_id=file.color.name)
    view = make_view(frame, mask, 0, PreprocessConfig())
    extents = object_extents(frame.points()[mask]) if file.depth else None
    return FeatureInput(view.color, view.normals, view.mask, extents, depth_measured=file.depth is not None)


def _view_image(path: Path) -> np.ndarray:
    try:
        with Image.open(path) as im:
            if im.width * im.height > MAX_VIEW_PIXELS:
                raise ViewFolderError(
                    f"{path}: {im.width}x{im.height} is over the {MAX_VIEW_PIXELS} pixel limit"
                )
            return np.asarray(im.convert("RGB") if im.mode in ("RGBA", "P", "LA", "CMYK") else im)
    except (OSError, UnidentifiedImageError, Image.DecompressionBombError) as exc:
        raise ViewFolderError(f"{path}: cannot read image ({exc})") from None


def _view_depth(path: Path, shape: tuple[int, int]) -> npt.NDArray[np.float32]:
    raw = _view_image(path)
    if raw.ndim != 2 or raw.dtype not in (np.uint16, np.int32) or raw.shape != shape:
        raise ViewFolderError(
            f"{path}: depth must be 16-bit millimetres of {shape}, got {raw.dtype} {raw.shape}"
        )
    depth = raw.astype(np.float32) / np.float32(1000.0)
    depth[depth <= 0] = np.nan
    return depth


def _view_mask(file: ViewFile, color: np.ndarray, depth: np.ndarray | None) -> npt.NDArray[np.bool_]:
    if file.mask is not None:
        raw = _view_image(file.mask)
        mask = (raw if raw.ndim == 2 else raw[..., 0]) > 127
        if mask.shape != color.shape[:2]:
            raise ViewFolderError(f"{file.mask}: mask is {mask.shape}, the image {color.shape[:2]}")
    elif depth is not None:
        mask = np.isfinite(depth)
    else:
        mask = ndimage.binary_fill_holes(ndimage.binary_opening(_foreground(color), iterations=2))
    if mask.sum() < 16:
        return np.ones(color.shape[:2], dtype=bool)  # nothing stands out: the whole image is the view
    return np.asarray(mask, dtype=bool)


def _foreground(color: np.ndarray) -> npt.NDArray[np.bool_]:
    """Pixels brighter than the dark background: its level is read off the image border."""
    level = color.max(axis=2)
    border = np.concatenate(
        [level[:2].ravel(), level[-2:].ravel(), level[:, :2].ravel(), level[:, -2:].ravel()]
    )
    return np.asarray(level > max(BACKGROUND_LEVEL, float(np.percentile(border, 90)) + BACKGROUND_LEVEL))


def _view_intrinsics(width: int, height: int) -> CameraIntrinsics:
    """The head camera's field of view at the view's size (only the normals' shape depends on it)."""
    full = CameraIntrinsics.default()
    f = full.fx * max(width / full.width, height / full.height)
    return CameraIntrinsics(width, height, f, f, (width - 1) / 2, (height - 1) / 2)
