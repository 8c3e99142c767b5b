"""From a tracked object's points to the two 224x224 images the feature extractor reads (Sec. III-C 2).

1. Mask: the object's 3-D points are back-projected through the organised index: a pixel belongs to the
   object when its own 3-D point lies within ``mask_radius`` of one of the object's points and above the
   table; the result is cleaned with small morphology (closing, hole filling, tiny islands dropped).
2. The mask's bbox is made square with a margin and used to crop the colour image and the surface-normals
   image (computed from the depth map of the crop, see :mod:`vision.normals`).
3. Outside the mask the background fades gradually (over ``fade`` of the crop's side) into the ImageNet
   mean colour, so the ImageNet-trained network responds less to the background (the paper's choice).
4. A view is accepted for learning only when the mask is stable (same shape and size as in the previous
   frame) and the object is not mostly occluded; the reason is stated either way.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from PIL import Image
from scipy import ndimage
from scipy.spatial import cKDTree

from vision.frame import RGBDFrame
from vision.normals import normals_image
from vision.segment import backproject, clean_mask

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float32]
IMAGENET_MEAN = (124, 116, 104)  # (0.485, 0.456, 0.406) · 255, the colour ResNet sees as "nothing"


@dataclass(frozen=True)
class PreprocessConfig:
    size: int = 224
    margin: float = 0.1  # added on each side of the square, as a share of the object's larger side
    fade: float = 0.08  # width of the fade to the mean colour, as a share of the output side
    mask_radius: float = 0.012
    min_height: float = 0.01  # above the table, metres
    max_color_distance: float = 0.6  # RGB in [0, 1]: a pixel this unlike the object point is a hand
    morphology: int = 2  # closing radius, pixels
    normals_smooth: int = 5
    # view acceptance
    min_mask_pixels: int = 150
    min_visible: float = 0.6  # share of the object's model seen in the scene
    max_shape_change: float = 0.3  # of the mask's principal extents since the previous frame
    max_area_change: float = 0.4


@dataclass
class View:
    """One preprocessed view of the object of interest, ready for the feature extractor."""

    color: npt.NDArray[np.uint8]  # (224, 224, 3)
    normals: npt.NDArray[np.uint8]  # (224, 224, 3)
    mask: BoolArray  # (224, 224)
    track_id: int
    stamp: float
    box: tuple[int, int, int]  # square crop in the frame: x0, y0, side (may extend past the image)
    accepted: bool
    reason: str


def mask_from_points(
    frame: RGBDFrame,
    object_points: FloatArray,
    plane: tuple[float, float, float, float] | None,
    config: PreprocessConfig,
    colors: FloatArray | None = None,
) -> BoolArray:
    """Back-project object points to a full-resolution mask through the organised cloud.

    With ``colors`` (the points' RGB in [0, 1], known from an earlier clean view) a pixel must also look
    like its nearest object point: fingers wrapped round the object are as near in 3-D, not in colour.
    """
    h, w = frame.shape
    mask = np.zeros((h, w), bool)
    pts = object_points[np.isfinite(object_points).all(axis=1) & (object_points[:, 2] > 1e-3)]
    if len(pts) == 0:
        return mask
    k = frame.intrinsics
    margin = int(np.ceil(k.fx * 2 * config.mask_radius / max(float(pts[:, 2].min()), 0.05)))
    u = k.fx * pts[:, 0] / pts[:, 2] + k.cx
    v = k.fy * pts[:, 1] / pts[:, 2] + k.cy
    x0, x1 = max(0, int(u.min()) - margin), min(w, int(np.ceil(u.max())) + 1 + margin)
    y0, y1 = max(0, int(v.min()) - margin), min(h, int(np.ceil(v.max())) + 1 + margin)
    if x1 <= x0 or y1 <= y0:
        return mask
    cloud = backproject(frame, (x0, y0, x1, y1))
    ok = np.isfinite(cloud).all(axis=-1)
    p = cloud[ok]
    if plane is not None:
        height = p @ np.asarray(plane[:3], np.float32) + np.float32(plane[3])
        keep = height >= config.min_height
    else:
        keep = np.ones(len(p), bool)
    dist = np.full(len(p), np.inf)
    nearest = np.zeros(len(p), np.int64)
    dist[keep], nearest[keep] = cKDTree(pts).query(p[keep], k=1, distance_upper_bound=config.mask_radius)
    hit = np.isfinite(dist)
    if colors is not None and len(colors) == len(object_points):
        seen = frame.color[y0:y1, x0:x1][ok][hit].astype(np.float32) / 255.0
        expected = colors[np.isfinite(object_points).all(axis=1) & (object_points[:, 2] > 1e-3)][nearest[hit]]
        hit[hit] = np.linalg.norm(seen - expected, axis=1) <= config.max_color_distance
    local = np.zeros(ok.shape, bool)
    local[ok] = hit
    mask[y0:y1, x0:x1] = local
    return clean_mask(mask, config.morphology)


def square_box(mask: BoolArray, margin: float) -> tuple[int, int, int]:
    """(x0, y0, side): the mask's bbox made square around its centre, plus a margin on each side."""
    x0, y0, x1, y1 = _bbox(mask)
    side = max(x1 - x0, y1 - y0)
    side = int(np.ceil(side * (1 + 2 * margin))) + 1
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return round(cx - side / 2), round(cy - side / 2), side


def crop(image: npt.NDArray, box: tuple[int, int, int], fill: float | tuple[int, ...]) -> npt.NDArray:
    """A square crop that may extend past the image; outside pixels get ``fill``."""
    x0, y0, side = box
    out = np.empty((side, side, *image.shape[2:]), image.dtype)
    h, w = image.shape[:2]
    sx0, sy0, sx1, sy1 = max(0, x0), max(0, y0), min(w, x0 + side), min(h, y0 + side)
    if (sx0, sy0, sx1, sy1) != (x0, y0, x0 + side, y0 + side):  # filled only where the image cannot
        out[...] = fill
    if sx1 > sx0 and sy1 > sy0:
        out[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = image[sy0:sy1, sx0:sx1]
    return out


def fade_weights(mask: BoolArray, width: float) -> FloatArray:
    """Per-pixel weight of the image: 1 on the mask, falling linearly to 0 over ``width`` pixels outside.

    Only pixels within ``width`` of the mask's bbox can weigh anything, so the distance transform runs on
    that window (every mask pixel lies in it: the same exact distances there) and the rest stays 0.
    """
    if not mask.any():
        return _fade(ndimage.distance_transform_edt(~mask), width)
    x0, y0, x1, y1 = _bbox(mask)
    reach = int(np.ceil(width)) + 1  # farther than width from every mask pixel beyond this
    h, w = mask.shape
    window = (slice(max(0, y0 - reach), min(h, y1 + reach)), slice(max(0, x0 - reach), min(w, x1 + reach)))
    weights = np.zeros(mask.shape, np.float32)
    weights[window] = _fade(ndimage.distance_transform_edt(~mask[window]), width)
    return weights


def _fade(distance: npt.NDArray[np.float64], width: float) -> FloatArray:
    return np.clip(1.0 - distance / max(width, 1e-6), 0.0, 1.0).astype(np.float32)


def blend_to_mean(image: npt.NDArray[np.uint8], alpha: FloatArray) -> npt.NDArray[np.uint8]:
    """Fade the background into the ImageNet mean colour with the weights of :func:`fade_weights`.

    Fixed-point (weights in 1/256): the same image to one grey level, several times faster than floats.
    """
    return _blend_all(alpha, image)[0]


def _blend_all(alpha: FloatArray, *images: npt.NDArray[np.uint8]) -> list[npt.NDArray[np.uint8]]:
    """:func:`blend_to_mean` of several images with one set of weights, the background term shared.

    The weights are repeated per channel first: every product is then between arrays of one shape
    (a weight broadcast along the 3-long channel axis runs numpy's inner loop 3 elements at a time,
    about four times slower for the same integers)."""
    weight = np.repeat(np.rint(alpha * 256.0).astype(np.uint16), 3).reshape(*alpha.shape, 3)
    background = 256 - weight
    background *= _mean_image(background.shape)
    background += np.uint16(128)
    out = []
    for image in images:
        blended = weight * image
        blended += background
        blended >>= 8
        out.append(blended.astype(np.uint8))
    return out


@functools.cache
def _mean_image(shape: tuple[int, ...]) -> npt.NDArray[np.uint16]:
    """The ImageNet mean colour as an image of ``shape`` (H, W, 3), read-only (shared between calls)."""
    image = np.broadcast_to(np.asarray(IMAGENET_MEAN, np.uint16), shape).copy()
    image.setflags(write=False)
    return image


def _resize(image: npt.NDArray[np.uint8], size: int) -> npt.NDArray[np.uint8]:
    return np.asarray(Image.fromarray(image).resize((size, size), Image.Resampling.BILINEAR))


def _resize_mask(mask: BoolArray, size: int) -> BoolArray:
    img = Image.fromarray(mask.astype(np.uint8) * 255).resize((size, size), Image.Resampling.BILINEAR)
    return np.asarray(img) >= 128


def make_view(
    frame: RGBDFrame,
    mask: BoolArray,
    track_id: int,
    config: PreprocessConfig,
    accepted: bool = True,
    reason: str = "",
) -> View:
    """Crop, colourise and fade one view of the masked object (the mask must not be empty)."""
    box = square_box(mask, config.margin)
    x0, y0, side = box
    h, w = frame.shape
    inner = (max(0, x0), max(0, y0), min(w, x0 + side), min(h, y0 + side))
    cloud = np.full((side, side, 3), np.nan, np.float32)
    cloud[inner[1] - y0 : inner[3] - y0, inner[0] - x0 : inner[2] - x0] = backproject(frame, inner)
    color = _resize(crop(frame.color, box, IMAGENET_MEAN), config.size)
    normals = _resize(normals_image(cloud, config.normals_smooth), config.size)
    small = _resize_mask(crop(mask, box, False), config.size)
    alpha = fade_weights(small, config.fade * config.size)
    faded_color, faded_normals = _blend_all(alpha, color, normals)
    return View(
        faded_color,
        faded_normals,
        small,
        track_id,
        frame.stamp,
        box,
        accepted,
        reason,
    )


class ViewGate:
    """Accepts a view only when the mask is stable and the object is mostly visible; says why not.

    Stable: the area and the mask's extents along its own principal axes (rotation-invariant, so an
    object the user turns stays stable) changed little since the previous frame.
    """

    def __init__(self, config: PreprocessConfig) -> None:
        self.config = config
        self._previous: tuple[int, FloatArray, int] | None = None  # track id, principal extents, area

    def reset(self) -> None:
        self._previous = None

    def judge(self, track_id: int, mask: BoolArray, visible: float, partial: bool) -> tuple[bool, str]:
        cfg = self.config
        area = int(np.count_nonzero(mask))
        extents = principal_extents(mask)
        previous, self._previous = self._previous, (track_id, extents, area)
        if area < cfg.min_mask_pixels:
            return False, f"mask too small ({area} px)"
        if partial:
            return False, "object cut by the image border"
        if visible < cfg.min_visible:
            return False, f"mostly occluded ({visible:.0%} of the object visible)"
        if previous is None or previous[0] != track_id:
            return False, "first view of this object: stability unknown"
        change = abs(area - previous[2]) / max(previous[2], 1)
        if change > cfg.max_area_change:
            return False, f"mask unstable (area changed {change:.0%})"
        shape_change = float(np.max(np.abs(extents - previous[1]) / np.maximum(previous[1], 1.0)))
        if shape_change > cfg.max_shape_change:
            return False, f"mask unstable (shape changed {shape_change:.0%})"
        return True, "stable and visible"


def principal_extents(mask: BoolArray) -> FloatArray:
    """Standard deviations (pixels) of the mask along its principal axes, largest first."""
    if not mask.any():
        return np.zeros(2, np.float32)
    x0, y0, x1, y1 = _bbox(mask)
    v, u = np.nonzero(mask[y0:y1, x0:x1])
    if len(u) < 3:
        return np.zeros(2, np.float32)
    cov = np.cov(np.stack([u, v]).astype(np.float64))
    return np.sqrt(np.maximum(np.linalg.eigvalsh(cov)[::-1], 0.0)).astype(np.float32)


def _bbox(mask: BoolArray) -> tuple[int, int, int, int]:
    rows, cols = np.any(mask, axis=1), np.any(mask, axis=0)
    y0, y1 = int(np.argmax(rows)), len(rows) - int(np.argmax(rows[::-1]))
    x0, x1 = int(np.argmax(cols)), len(cols) - int(np.argmax(cols[::-1]))
    return x0, y0, x1, y1
