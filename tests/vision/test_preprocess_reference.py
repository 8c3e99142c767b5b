"""The fast view crop (issue 13 speed) gives the same views as the plain formulation, bit for bit.

The references below are the straightforward code ``make_view`` and ``surface_normals`` had before they
were sped up (normals on contiguous planes and only on the interior, the sign flip without a boolean
gather, one shared background term for both fades); the real captures are the benchmark's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from scipy.ndimage import uniform_filter

from vision.frame import RGBDFrame
from vision.normals import normals_image, surface_normals
from vision.pipeline import VisionPipeline
from vision.preprocess import (
    IMAGENET_MEAN,
    PreprocessConfig,
    View,
    _resize,
    _resize_mask,
    blend_to_mean,
    crop,
    fade_weights,
    make_view,
    square_box,
)
from vision.segment import backproject

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data"
REAL = ("mosd/learn21.pcd", "mosd/learn33.pcd", "pcl/table_scene_mug_stereo_textured.pcd")


def reference_normals(points: np.ndarray, smooth: int = 5, step: int = 2) -> np.ndarray:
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
        flip = np.sum(normals * smoothed, axis=-1) > 0
    normals[flip] *= -1
    return normals.astype(np.float32)


def reference_blend(image: npt.NDArray[np.uint8], alpha: np.ndarray) -> npt.NDArray[np.uint8]:
    weight = np.rint(alpha * 256.0).astype(np.uint16)[..., None]
    mean = np.asarray(IMAGENET_MEAN, np.uint16)
    return np.asarray(((weight * image + (256 - weight) * mean + 128) >> 8).astype(np.uint8))


def reference_view(frame: RGBDFrame, mask: np.ndarray, config: PreprocessConfig) -> View:
    box = square_box(mask, config.margin)
    x0, y0, side = box
    h, w = frame.shape
    inner = (max(0, x0), max(0, y0), min(w, x0 + side), min(h, y0 + side))
    cloud = np.full((side, side, 3), np.nan, np.float32)
    cloud[inner[1] - y0 : inner[3] - y0, inner[0] - x0 : inner[2] - x0] = backproject(frame, inner)
    normals = reference_normals(cloud, config.normals_smooth)
    normals_rgb = np.clip(np.rint(np.nan_to_num((normals + 1.0) * 127.5, nan=128.0)), 0, 255).astype(np.uint8)
    color = _resize(crop(frame.color, box, IMAGENET_MEAN), config.size)
    small = _resize_mask(crop(mask, box, False), config.size)
    alpha = fade_weights(small, config.fade * config.size)
    resized = _resize(normals_rgb, config.size)
    return View(reference_blend(color, alpha), reference_blend(resized, alpha), small, 0, 0.0, box, True, "")


def _assert_same_view(frame: RGBDFrame, mask: np.ndarray, config: PreprocessConfig) -> None:
    fast, plain = make_view(frame, mask, 3, config), reference_view(frame, mask, config)
    assert fast.box == plain.box
    np.testing.assert_array_equal(fast.mask, plain.mask)
    np.testing.assert_array_equal(fast.color, plain.color)
    np.testing.assert_array_equal(fast.normals, plain.normals)


def _masks(frame: RGBDFrame) -> list[np.ndarray]:
    result = VisionPipeline().process(frame)
    return [o.mask for o in result.objects if o.mask.any()]


@pytest.mark.parametrize(("smooth", "step"), [(5, 2), (3, 1), (7, 3)])
def test_normals_match_the_reference(smooth: int, step: int) -> None:
    rng = np.random.default_rng(smooth)
    for shape in ((60, 80), (40, 40), (5, 30), (3, 3)):
        v, u = np.indices(shape, dtype=np.float32)
        z = 0.8 + 0.002 * u + 0.001 * v + rng.normal(0, 0.001, shape).astype(np.float32)
        points = np.stack([(u - 20) / 500 * z, (v - 20) / 500 * z, z], -1).astype(np.float32)
        points[rng.random(shape) < 0.1] = np.nan  # missing depth
        points[: shape[0] // 3, : shape[1] // 3, 1] = np.nan  # one channel missing only
        expected, got = reference_normals(points, smooth, step), surface_normals(points, smooth, step)
        np.testing.assert_array_equal(np.isnan(got), np.isnan(expected))
        np.testing.assert_array_equal(got, expected)
        if min(shape) <= 2 * step:  # no pixel has both central differences
            assert np.isnan(got).all()
        elif min(shape) >= 40:
            assert np.isfinite(got).mean() > 0.3
        assert normals_image(points, smooth, step).dtype == np.uint8


def test_blend_matches_the_reference() -> None:
    rng = np.random.default_rng(0)
    image = rng.integers(0, 256, (50, 70, 3), dtype=np.uint8)
    alpha = rng.random((50, 70)).astype(np.float32)
    alpha[:10] = 0.0
    alpha[-10:] = 1.0
    np.testing.assert_array_equal(blend_to_mean(image, alpha), reference_blend(image, alpha))


def test_view_matches_the_reference_on_synthetic_frames() -> None:
    from vision.synthetic.showing import render_showing

    frames = render_showing("mug", 1, 1, n_frames=3, seed=0)
    config = PreprocessConfig()
    masks = 0
    for frame in frames:
        for mask in _masks(frame):
            _assert_same_view(frame, mask, config)
            masks += 1
        edge = np.zeros(frame.shape, bool)  # a mask on the border: the square crop leaves the image
        edge[: frame.shape[0] // 5, -frame.shape[1] // 6 :] = True
        _assert_same_view(frame, edge, config)
    assert masks >= len(frames)


@pytest.mark.parametrize("name", REAL)
def test_view_matches_the_reference_on_real_captures(name: str) -> None:
    path = DATA / name
    if not path.exists():
        pytest.skip(f"real capture not found at {path} (../shared/data)")
    from vision.sources.pcd import read_pcd

    frame = read_pcd(path)
    masks = _masks(frame)
    assert masks
    for mask in masks:
        _assert_same_view(frame, mask, PreprocessConfig())


def test_normals_leave_the_input_alone() -> None:
    planes = np.full((3, 20, 30), 0.5, np.float32)
    planes[2] = 1.0
    planes[:, 5:8, 5:8] = np.nan
    points = np.moveaxis(planes, 0, -1)  # an (H, W, 3) view of channel-first storage
    before = points.copy()
    np.testing.assert_array_equal(surface_normals(points), reference_normals(points))
    np.testing.assert_array_equal(points, before)
