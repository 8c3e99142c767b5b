"""Touching, stacked and container scenes (issue 13): real mOSD captures and the geometric helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from vision.scoring import ground_truth, predicted_labels, score_scene
from vision.segment import (
    NearGrid,
    _boundaries,
    _close_cross,
    _dilate_cross,
    _fill_holes,
    _within_wall,
    clean_mask_in,
    segment,
)

MOSD = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mosd"


def _scene(name: str):
    path = MOSD / f"{name}.pcd"
    if not path.exists():
        pytest.skip(f"mOSD scene not found: {path} (../shared/data/mosd relative to the repo)")
    from vision.sources.pcd import read_pcd

    return read_pcd(path)


def _score(name: str, merge_parts: bool):
    frame = _scene(name)
    labels = np.asarray(frame.metadata["labels"])
    candidates = segment(frame).candidates
    predicted = predicted_labels(candidates, frame.shape, parts=not merge_parts)
    truth = ground_truth(labels, "mosd", merge_parts)
    return score_scene(name, truth, predicted, labels > 0), [c for c in candidates if c.usable]


def test_stacked_and_hidden_boxes_are_four_parts() -> None:
    """learn24: boxes stacked on a box with one partly hidden: every part is found."""
    score, _ = _score("learn24", merge_parts=False)
    assert score.objects == 4
    assert score.found_mask == 4 and score.correct_mask == 4


def test_three_stacked_boxes_are_three_parts() -> None:
    """learn22: three boxes stacked with offsets are three geometric parts (as objects the middle one is
    still joined to the top one: docs/VISION.md, known limits)."""
    score, _ = _score("learn22", merge_parts=False)
    assert score.objects == 3
    assert score.found_mask == 3 and score.correct_mask == 3


def test_pot_seen_over_its_front_wall_is_one_object_with_parts() -> None:
    """learn37: the pot's front wall and its inside are two Euclidean clusters (the rim has no depth);
    they are one object, whose parts are scored against mOSD's per-part labels."""
    score, objects = _score("learn37", merge_parts=True)
    assert score.objects == 3 and score.found_mask == 3
    assert any(len(c.parts) >= 2 for c in objects)
    parts, _ = _score("learn37", merge_parts=False)
    assert parts.segments > len(objects)


def test_fill_holes_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    for i in range(100):
        mask = rng.random((int(rng.integers(1, 30)), int(rng.integers(1, 30)))) < (0.3 + 0.4 * (i % 2))
        assert np.array_equal(_fill_holes(mask), ndimage.binary_fill_holes(mask))


def test_shifted_morphology_matches_scipy() -> None:
    rng = np.random.default_rng(2)
    cross = ndimage.generate_binary_structure(2, 1)
    for i in range(200):
        mask = rng.random((int(rng.integers(1, 40)), int(rng.integers(1, 40)))) < (0.2 + 0.6 * (i % 3) / 2)
        n = int(rng.integers(1, 4))
        assert np.array_equal(_dilate_cross(mask, n), ndimage.binary_dilation(mask, cross, iterations=n))
        assert np.array_equal(_close_cross(mask, n), ndimage.binary_closing(mask, cross, iterations=n))


def test_clean_mask_in_a_window_gives_the_whole_frame_answer_and_its_bbox() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        frame = np.zeros((60, 80), bool)
        x0, y0 = int(rng.integers(0, 50)), int(rng.integers(0, 30))
        frame[y0 : y0 + 25, x0 : x0 + 25] = rng.random((25, 25))[: 60 - y0, : 80 - x0] < 0.7
        window = (x0, y0, min(80, x0 + 25), min(60, y0 + 25))
        whole, whole_box = clean_mask_in(frame, 2)
        local, local_box = clean_mask_in(frame, 2, window)
        assert np.array_equal(whole, local) and whole_box == local_box
        if whole.any():
            rows, cols = np.nonzero(whole)
            assert whole_box == (cols.min(), rows.min(), cols.max() + 1, rows.max() + 1)
    assert clean_mask_in(np.zeros((5, 5), bool), 2)[1] is None


def test_part_boundaries_sum_the_steps_in_edge_order() -> None:
    rng = np.random.default_rng(4)
    grid = rng.integers(1, 4, (12, 15)).astype(np.int64)
    pts = rng.normal(0.8, 0.05, (12, 15, 3)).astype(np.float32)
    inside = rng.random((12, 15)) < 0.8
    expected: dict[tuple[int, int], list[float]] = {}
    for axis in (0, 1):  # the plain loop over every boundary edge
        for r in range(12 - (axis == 0)):
            for c in range(15 - (axis == 1)):
                r2, c2 = (r + 1, c) if axis == 0 else (r, c + 1)
                p, q = int(grid[r, c]), int(grid[r2, c2])
                if p == q or not (inside[r, c] and inside[r2, c2]):
                    continue
                dz = float(pts[r, c, 2] - pts[r2, c2, 2])
                for key, d in (((p, q), dz), ((q, p), -dz)):
                    entry = expected.setdefault(key, [0.0, 0.0])
                    entry[0] += 1.0
                    entry[1] += d
    got = _boundaries(grid, pts, inside)
    assert got == {k: (int(n), total / n) for k, (n, total) in expected.items()}
    assert _boundaries(np.ones((4, 4), np.int64), pts[:4, :4], inside[:4, :4]) == {}


def test_near_grid_agrees_with_a_kd_tree_up_to_a_cell() -> None:
    rng = np.random.default_rng(1)
    points = rng.uniform(0, 0.2, (500, 3)).astype(np.float32)
    query = rng.uniform(-0.02, 0.22, (5000, 3)).astype(np.float32)
    radius = 0.012
    near = NearGrid(points, radius).contains(query)
    dist, _ = cKDTree(points).query(query)
    assert near[dist < radius - 0.01].all()  # surely within: in
    assert not near[dist > radius + 0.01].any()  # surely beyond: out
    assert np.mean(near == (dist < radius)) > 0.9


def test_within_wall_needs_a_curved_wall() -> None:
    angle = np.linspace(-np.pi * 0.9, -np.pi * 0.1, 60)  # the front arc of a 10 cm pot
    arc = np.stack([0.1 * np.cos(angle), 0.1 * np.sin(angle)], -1).astype(np.float32)
    inside = np.array([[0.0, 0.02], [0.03, 0.0]], np.float32)
    behind_far = np.array([[0.0, 0.3]], np.float32)
    assert _within_wall(inside, arc)
    assert not _within_wall(behind_far, arc)
    flat = np.stack([np.linspace(-0.1, 0.1, 60), np.zeros(60)], -1).astype(np.float32)  # a box face
    assert not _within_wall(np.array([[0.0, 0.05]], np.float32), flat)
