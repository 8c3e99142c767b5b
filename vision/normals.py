"""Surface-normals colourisation of a depth map (Part & Lemon): depth made readable by an RGB network.

ResNet expects three colour channels; Part & Lemon colourise depth by its surface normals, mapping each
unit normal's (x, y, z) from [-1, 1] to [0, 255]. Normals come from the depth map itself (never from a
renderer's ground truth): back-projected points are smoothed with a NaN-aware box filter (depth noise
and millimetre quantisation make per-pixel differences meaningless), then the normal is the cross
product of the horizontal and vertical central differences, oriented towards the camera.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy.ndimage import uniform_filter

FloatArray = npt.NDArray[np.float32]


def surface_normals(points: FloatArray, smooth: int = 5, step: int = 2) -> FloatArray:
    """Unit normals (H, W, 3) of an organised cloud (H, W, 3); NaN where they cannot be computed.

    An (H, W, 3) view of :func:`normal_planes`' (3, H, W) planes.
    """
    return np.moveaxis(normal_planes(points, smooth, step), 0, -1)


def normal_planes(points: FloatArray, smooth: int = 5, step: int = 2) -> FloatArray:
    """The normals of :func:`surface_normals` as contiguous (3, H, W) planes, the layout they are computed in
    (callers that work per coordinate, as the segmenter's crease test, skip a transposing copy).

    Worked on contiguous (3, H, W) planes and, past the smoothing, only on the interior that has both
    central differences: the same floats as the plain (H, W, 3) formulation, a few times faster.
    """
    h, w = points.shape[:2]
    normals = np.full((3, h, w), np.nan, np.float32)
    planes = np.array(np.moveaxis(points, -1, 0), dtype=np.float32, order="C")  # a copy: zeroed below
    valid = np.isfinite(planes).all(axis=0)
    weight = uniform_filter(valid.astype(np.float32), smooth, mode="nearest")
    # Boolean-mask assignment walks the mask once per plane and is slow on scattered pixels; the
    # invalid pixels' flat indices, found once, address each plane directly (the same stores).
    invalid = np.flatnonzero(~valid)
    for plane in planes:
        plane.ravel()[invalid] = 0.0
    planes = uniform_filter(planes, (1, smooth, smooth), mode="nearest")  # the size-1 axis is skipped
    with np.errstate(invalid="ignore", divide="ignore"):
        planes /= weight
    for plane in planes:
        plane.ravel()[invalid] = np.nan
    if h <= 2 * step or w <= 2 * step:
        return normals
    inner = planes[:, step:-step, step:-step]
    du = planes[:, step:-step, 2 * step :] - planes[:, step:-step, : -2 * step]
    dv = planes[:, 2 * step :, step:-step] - planes[:, : -2 * step, step:-step]
    n = np.empty_like(du)
    n[0] = du[1] * dv[2] - du[2] * dv[1]
    n[1] = du[2] * dv[0] - du[0] * dv[2]
    n[2] = du[0] * dv[1] - du[1] * dv[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        n /= np.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        # Orient towards the camera: a visible surface faces the ray's origin.
        flip = n[0] * inner[0] + n[1] * inner[1] + n[2] * inner[2] > 0
    # A multiplication by -1 or 1 is the negation exactly (where ``flip`` holds, n is finite), at a
    # fifth of the cost of a masked ``np.negative(..., where=flip)``.
    n *= np.where(flip, np.float32(-1.0), np.float32(1.0))
    normals[:, step:-step, step:-step] = n
    return normals


def normals_image(points: FloatArray, smooth: int = 5, step: int = 2) -> npt.NDArray[np.uint8]:
    """The normals as an RGB image: (n + 1) / 2 · 255; pixels without a normal get mid-grey.

    Worked in place on the contiguous (3, H, W) planes and interleaved only as bytes at the end: the
    same values as on the (H, W, 3) view, without strided float passes."""
    image = normal_planes(points, smooth, step)
    image += 1.0
    image *= 127.5
    np.nan_to_num(image, copy=False, nan=128.0)
    np.rint(image, out=image)
    np.clip(image, 0, 255, out=image)
    return np.ascontiguousarray(np.moveaxis(image.astype(np.uint8), 0, -1))
