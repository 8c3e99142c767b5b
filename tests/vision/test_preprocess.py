"""Masks, square crops, the fade to the ImageNet mean, surface normals and view acceptance."""

from __future__ import annotations

import numpy as np
import pytest
from test_segment import FLOOR, TABLE, cube, render_scene

from vision.frame import CameraIntrinsics
from vision.normals import normals_image, surface_normals
from vision.preprocess import (
    IMAGENET_MEAN,
    PreprocessConfig,
    ViewGate,
    blend_to_mean,
    clean_mask,
    crop,
    fade_weights,
    make_view,
    mask_from_points,
    square_box,
)
from vision.segment import segment


def _plane_points(normal: tuple[float, float, float], d: float = 1.0, size: int = 40) -> np.ndarray:
    """Organised points of the plane n·p = -d... seen by a pinhole camera (f = 50)."""
    k = CameraIntrinsics(size, size, 50.0, 50.0, (size - 1) / 2, (size - 1) / 2)
    v, u = np.indices((size, size), dtype=np.float64)
    rays = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], axis=-1)
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    t = d / (rays @ -n)
    return (rays * t[..., None]).astype(np.float32)


def test_normals_of_planes() -> None:
    facing = surface_normals(_plane_points((0.0, 0.0, -1.0)))
    inner = facing[5:-5, 5:-5].reshape(-1, 3)
    np.testing.assert_allclose(inner, np.tile([0.0, 0.0, -1.0], (len(inner), 1)), atol=1e-3)
    tilted = surface_normals(_plane_points((0.0, -0.6, -0.8)))[5:-5, 5:-5].reshape(-1, 3)
    np.testing.assert_allclose(tilted.mean(axis=0), [0.0, -0.6, -0.8], atol=2e-3)
    image = normals_image(_plane_points((0.0, 0.0, -1.0)))
    assert tuple(image[20, 20]) == (128, 128, 0)


def test_normals_ignore_missing_depth() -> None:
    pts = _plane_points((0.0, 0.0, -1.0))
    pts[10:14, 10:14] = np.nan
    normals = surface_normals(pts)
    assert np.isnan(normals[11, 11]).all()
    np.testing.assert_allclose(normals[25, 25], [0.0, 0.0, -1.0], atol=1e-3)
    assert tuple(normals_image(pts)[11, 11]) == (128, 128, 128)


def test_square_box_and_crop_beyond_the_image() -> None:
    mask = np.zeros((50, 80), bool)
    mask[0:10, 70:80] = True  # in the top-right corner
    x0, y0, side = square_box(mask, 0.2)
    assert side >= 14 and x0 + side > 80 and y0 < 0
    image = np.full((50, 80, 3), 7, np.uint8)
    out = crop(image, (x0, y0, side), IMAGENET_MEAN)
    assert out.shape == (side, side, 3)
    assert tuple(out[0, 0]) == IMAGENET_MEAN and tuple(out[-y0 + 1, 1]) == (7, 7, 7)


def test_fade_is_gradual_and_reaches_the_mean() -> None:
    mask = np.zeros((100, 100), bool)
    mask[40:60, 40:60] = True
    alpha = fade_weights(mask, 20.0)
    assert alpha[50, 50] == 1.0 and alpha[0, 0] == 0.0
    row = alpha[50, 60:85]
    assert np.all(np.diff(row) <= 0) and 0.3 < row[10] < 0.7
    image = np.zeros((100, 100, 3), np.uint8)
    faded = blend_to_mean(image, alpha)
    assert tuple(faded[50, 50]) == (0, 0, 0) and tuple(faded[0, 0]) == IMAGENET_MEAN


def test_clean_mask_fills_holes_and_drops_specks() -> None:
    mask = np.zeros((60, 60), bool)
    mask[10:40, 10:40] = True
    mask[20:23, 20:23] = False  # a hole (missing depth)
    mask[55, 55] = True  # a speck
    out = clean_mask(mask, 2)
    assert out[21, 21] and not out[55, 55] and out[10:40, 10:40].all()


def test_view_of_a_segmented_object() -> None:
    frame = render_scene([TABLE, FLOOR, cube(0.0, 0.0, 0.08)])
    result = segment(frame)
    cand = next(c for c in result.candidates if c.usable)
    assert result.plane is not None
    config = PreprocessConfig()
    # The mask back-projected from the object's voxels equals the segmenter's own mask.
    mask = mask_from_points(frame, cand.points, result.plane.coefficients, config)
    truth = frame.metadata["ids"] == 2
    assert (mask & truth).sum() / (mask | truth).sum() > 0.9
    view = make_view(frame, mask, 7, config)
    assert view.color.shape == (224, 224, 3) and view.normals.shape == (224, 224, 3)
    assert view.color.dtype == np.uint8 and view.mask.shape == (224, 224)
    assert view.track_id == 7
    assert 0.3 < view.mask.mean() < 0.8  # square crop with a margin around the object
    assert tuple(view.color[0, 0]) == IMAGENET_MEAN and tuple(view.normals[0, 0]) == IMAGENET_MEAN
    centre = view.color[view.mask].mean(axis=0)
    assert centre[0] > 150 and centre[2] < 80  # the red cube, not the faded background


def test_colour_check_rejects_a_hand_around_the_object() -> None:
    frame = render_scene([TABLE, FLOOR, cube(0.0, 0.0, 0.08)])
    result = segment(frame)
    cand = next(c for c in result.candidates if c.usable)
    assert result.plane is not None
    plane = result.plane.coefficients
    config = PreprocessConfig()
    wrong = np.tile([0.9, 0.7, 0.6], (len(cand.points), 1)).astype(np.float32)  # skin-coloured "object"
    assert not mask_from_points(frame, cand.points, plane, config, wrong).any()
    assert mask_from_points(frame, cand.points, plane, config, cand.colors).sum() > 0.9 * cand.mask.sum()


def test_view_gate_reasons() -> None:
    gate = ViewGate(PreprocessConfig())
    mask = np.zeros((100, 100), bool)
    mask[30:70, 30:70] = True
    assert gate.judge(1, mask, 1.0, False) == (False, "first view of this object: stability unknown")
    assert gate.judge(1, mask, 1.0, False) == (True, "stable and visible")
    accepted, reason = gate.judge(1, mask, 0.2, False)
    assert not accepted and "occluded" in reason
    accepted, reason = gate.judge(1, mask, 1.0, True)
    assert not accepted and "border" in reason
    half = mask.copy()
    half[30:70, 50:70] = False
    accepted, reason = gate.judge(1, half, 1.0, False)
    assert not accepted and "unstable" in reason
    accepted, reason = gate.judge(1, np.zeros_like(mask), 1.0, False)
    assert not accepted and "too small" in reason


def test_view_gate_keeps_a_turning_thin_object_stable() -> None:
    gate = ViewGate(PreprocessConfig())
    v, u = np.indices((200, 200)) - 100.0
    verdicts = []
    for angle in np.radians([0, 12, 24, 36]):  # a toothbrush-like bar the user turns
        along = u * np.cos(angle) + v * np.sin(angle)
        across = -u * np.sin(angle) + v * np.cos(angle)
        verdicts.append(gate.judge(3, (np.abs(along) < 70) & (np.abs(across) < 5), 1.0, False))
    assert [accepted for accepted, _ in verdicts] == [False, True, True, True]
    longer = (np.abs(u) < 70) & (np.abs(v) < 12)  # suddenly twice as wide: a hand merged with it
    accepted, reason = gate.judge(3, longer, 1.0, False)
    assert not accepted and "unstable" in reason


@pytest.mark.parametrize("margin", [0.0, 0.25])
def test_square_box_is_square_and_contains_the_mask(margin: float) -> None:
    mask = np.zeros((200, 300), bool)
    mask[50:80, 100:200] = True
    x0, y0, side = square_box(mask, margin)
    assert x0 <= 100 and y0 <= 50 and x0 + side >= 200 and y0 + side >= 80
    assert side == pytest.approx(100 * (1 + 2 * margin), abs=2)


def test_fade_weights_equal_the_whole_image_distance_transform() -> None:
    from scipy import ndimage

    rng = np.random.default_rng(5)
    for i in range(60):
        mask = np.zeros((int(rng.integers(1, 90)), int(rng.integers(1, 90))), bool)
        if i % 6:
            y0, x0 = int(rng.integers(0, mask.shape[0])), int(rng.integers(0, mask.shape[1]))
            mask[y0 : y0 + int(rng.integers(1, 40)), x0 : x0 + int(rng.integers(1, 40))] = True
            mask &= rng.random(mask.shape) < 0.8
        for width in (2.5, 17.92):
            whole = np.clip(1.0 - ndimage.distance_transform_edt(~mask) / width, 0.0, 1.0).astype(np.float32)
            np.testing.assert_array_equal(fade_weights(mask, width), whole)
