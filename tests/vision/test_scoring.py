"""Segmentation scoring on labelled frames: the counts on hand-made label images, and the CLI on mOSD."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from vision.scoring import ground_truth, label_image, score_scene, summarise

MOSD = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "mosd"


def _boxes() -> np.ndarray:
    truth = np.zeros((40, 60), np.int64)
    truth[5:15, 5:15] = 1
    truth[5:15, 15:20] = 2  # touching object 1, half its size
    truth[25:35, 40:55] = 3
    return truth


def test_perfect_segmentation_scores_one() -> None:
    truth = _boxes()
    score = score_scene("s", truth, truth, np.ones(truth.shape, bool))
    assert (score.found_mask, score.correct_mask, score.found_box, score.correct_box) == (3, 3, 3, 3)
    assert score.ious == [1.0, 1.0, 1.0]
    assert (score.over_segmented, score.under_segmented) == (0, 0)


def test_merged_touching_objects_are_under_segmentation() -> None:
    truth = _boxes()
    predicted = np.where(truth == 2, 1, truth)  # objects 1 and 2 as one segment
    score = score_scene("s", truth, predicted, np.ones(truth.shape, bool))
    assert score.found_mask == 2 and score.correct_mask == 2 and score.segments == 2
    assert score.under_segmented == 1 and score.over_segmented == 0
    assert sorted(round(v, 2) for v in score.ious) == [0.33, 0.67, 1.0]


def test_split_object_is_over_segmentation_and_pixels_without_depth_do_not_count() -> None:
    truth = _boxes()
    predicted = truth.copy()
    predicted[25:35, 48:55] = 4  # object 3 in two halves
    valid = np.ones(truth.shape, bool)
    valid[0:4] = False
    predicted[0:4] = 5  # a segment only on pixels without depth: not a segment at all
    score = score_scene("s", truth, predicted, valid)
    assert score.over_segmented == 1 and score.found_mask == 3  # the larger half still has IoU 0.53
    assert score.segments == 4  # 1, 2, 3, 4; 5 has no pixel with depth
    total = summarise([score])
    assert total["recall_mask"] == 1.0 and total["precision_mask"] == 0.75


def test_mosd_scheme_parts_and_objects() -> None:
    labels = np.array([[0, 1, 2, 20, 21, 30]])
    assert ground_truth(labels).tolist() == [[0, 0, 0, 20, 21, 30]]
    assert ground_truth(labels, "mosd", merge_parts=True).tolist() == [[0, 0, 0, 2, 2, 3]]
    ids = np.array([[0, 1, 2, 3]])
    assert ground_truth(ids).tolist() == [[0, 1, 2, 3]]  # no 20+ labels with a table: plain ids


def test_label_image_keeps_the_first_owner() -> None:
    a = np.zeros((3, 3), bool)
    a[0] = True
    b = np.ones((3, 3), bool)
    assert label_image([a, b], (3, 3)).tolist() == [[1, 1, 1], [2, 2, 2], [2, 2, 2]]


@pytest.mark.slow
def test_eval_segmentation_cli_on_mosd(tmp_path: Path) -> None:
    """Two real scenes (separate boxes; a box standing on a box) and a file without labels."""
    scenes = [MOSD / "learn0.pcd", MOSD / "learn17.pcd"]
    if not all(p.exists() for p in scenes):
        pytest.skip(f"mOSD scenes not found at {MOSD} (../shared/data/mosd)")
    plain = tmp_path / "plain.pcd"
    plain.write_bytes(
        b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 4\nHEIGHT 4\nPOINTS 16\nDATA ascii\n"
        + b"".join(f"{x * 0.01} {y * 0.01} 1.0\n".encode() for y in range(4) for x in range(4))
    )
    args = [
        sys.executable,
        "-m",
        "bridge.cli",
        "eval",
        "segmentation",
        *map(str, scenes),
        str(plain),
        "--json",
    ]
    done = subprocess.run(args, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 1, done.stderr  # the unlabelled file is an error entry
    out = json.loads(done.stdout)
    assert "no label field" in out["errors"][0]["message"]
    by_name = {s["scene"]: s for s in out["scenes"]}
    assert by_name["learn0"]["found_mask"] == by_name["learn0"]["objects"] == 2
    assert by_name["learn17"]["found_mask"] == 2  # the stacked boxes come out as two segments
    assert out["total"]["recall_mask"] == 1.0 and out["total"]["median_mask_iou"] >= 0.85


def test_unorganised_scene_is_segmented_like_the_organised_one(tmp_path: Path) -> None:
    """A HEIGHT 1 copy of a stacked-box scene (points shuffled, NaNs dropped) is not refused."""
    from vision.scoring import ground_truth, label_image, score_scene
    from vision.segment import segment
    from vision.sources.pcd import read_pcd

    source = MOSD / "learn17.pcd"
    if not source.exists():
        pytest.skip(f"mOSD scenes not found at {MOSD} (../shared/data/mosd)")
    frame = read_pcd(source)
    pts = np.asarray(frame.metadata["points"]).reshape(-1, 3)
    ok = np.isfinite(pts).all(axis=1)
    order = np.random.default_rng(0).permutation(int(ok.sum()))
    rgb = frame.color.reshape(-1, 3)[ok][order].astype(np.uint32)
    rec = np.zeros(len(order), [("label", "<u4"), ("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("rgba", "<u4")])
    rec["label"] = np.asarray(frame.metadata["labels"]).reshape(-1)[ok][order]
    rec["x"], rec["y"], rec["z"] = pts[ok][order].T
    rec["rgba"] = (rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]
    n = len(rec)
    path = tmp_path / "flat.pcd"
    path.write_bytes(
        b"FIELDS label x y z rgba\nSIZE 4 4 4 4 4\nTYPE U F F F U\nCOUNT 1 1 1 1 1\n"
        + f"WIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA binary\n".encode()
        + rec.tobytes()
    )
    flat = read_pcd(path)
    assert flat.metadata["virtual_pixels"] is True
    assert np.isfinite(flat.depth).sum() == n  # one point per pixel: the grid's phase was found
    result = segment(flat)
    predicted = label_image([c.mask for c in result.candidates if c.usable], flat.shape)
    labels = np.asarray(flat.metadata["labels"])
    score = score_scene("flat", ground_truth(labels), predicted, labels > 0)
    assert score.found_mask == score.objects == 2


def test_parts_are_scored_against_per_part_labels_objects_against_objects() -> None:
    from types import SimpleNamespace

    from vision.scoring import predicted_labels, scores_parts

    wall, inside = np.zeros((4, 4), bool), np.zeros((4, 4), bool)
    wall[3], inside[:3] = True, True
    pot = SimpleNamespace(usable=True, mask=wall | inside, parts=(wall, inside))
    box = SimpleNamespace(usable=True, mask=np.zeros((4, 4), bool), parts=())
    assert predicted_labels([pot, box], (4, 4), parts=True).max() == 2  # the pot's two parts, no box pixel
    assert predicted_labels([pot, box], (4, 4), parts=False).max() == 1
    mosd = np.array([[0, 1, 20, 30]])
    assert scores_parts(mosd) and not scores_parts(mosd, merge_parts=True)
    assert not scores_parts(np.array([[0, 1, 2]]))  # plain ids: objects
