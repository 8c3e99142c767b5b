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
    """Unit normals (H, W, 3) of an organised cloud (H, W, 3); NaN where they cannot be computed."""
    valid = np.asarray(np.isfinite(points).all(axis=-1), dtype=bool)
    filled = np.where(valid[..., None], points, 0.0).astype(np.float32)
    weight = uniform_filter(valid.astype(np.float32), smooth, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        smoothed = np.stack([uniform_filter(filled[..., i], smooth, mode="nearest") for i in range(3)], -1)
        smoothed /= weight[..., None]
    smoothed[~valid] = np.nan
    du = np.full_like(smoothed, np.nan)
    dv = np.full_like(smoothed, np.nan)
    du[:, step:-step] = smoothed[:, 2 * step :] - smoothed[:, : -2 * step]
    dv[step:-step] = smoothed[2 * step :] - smoothed[: -2 * step]
    normals = np.cross(du, dv)
    with np.errstate(invalid="ignore", divide="ignore"):
        normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
        # Orient towards the camera: a visible surface faces the ray's origin.
        flip = np.sum(normals * smoothed, axis=-1) > 0
    normals[flip] *= -1
    return normals.astype(np.float32)


def normals_image(points: FloatArray, smooth: int = 5, step: int = 2) -> npt.NDArray[np.uint8]:
    """The normals as an RGB image: (n + 1) / 2 · 255; pixels without a normal get mid-grey."""
    normals = surface_normals(points, smooth, step)
    image = np.nan_to_num((normals + 1.0) * 127.5, nan=128.0)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)
