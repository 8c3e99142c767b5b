"""Touching, stacked and container scenes (issue 13): real mOSD captures and the geometric helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

from vision.scoring import ground_truth, predicted_labels, score_scene
from vision.segment import NearGrid, _fill_holes, _within_wall, segment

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
