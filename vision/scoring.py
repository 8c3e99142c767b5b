"""Score a segmentation against per-pixel ground-truth labels (mOSD scheme or plain object ids).

A lab that labels its own captures (a ``label`` field in the PCD) measures the pipeline with
``apprentice eval segmentation``. Definitions (all on pixels with a ground-truth label > 0, i.e. with
depth; a predicted mask's filled holes without depth are not counted):

* A ground-truth object is **found** (recall) when some segment's mask IoU with it is ≥ 0.5; a segment
  is **correct** (precision) when its mask IoU with some object is ≥ 0.5. With IoU > 0.5 at most one
  partner can qualify, so no assignment problem arises. The *box* variants use the pixel boxes.
* **Mask IoU** per object is its best segment's (0 when no segment overlaps); mean and median over objects.
* **Over-segmented**: an object in which two or more segments each lie mostly (> 50 % of their pixels).
  **Under-segmented**: a segment in which two or more objects each lie mostly.

Label schemes: ``mosd`` (0 = no depth, 1–9 the table, 20–29 the parts of the first object, 30–39 of the
second, …): each label ≥ 10 is one ground-truth segment, the disjoint parts of an occluded object
being labelled apart on purpose for model-free evaluation (the dataset's README), and so are a cup's
inside and a pot's handles; ``merge_parts`` gives one segment per object (label // 10). ``ids``: 0 =
unlabelled, every other value one object. Parts are scored against the segmenter's parts
(``Candidate.parts``: the pieces an object was joined from), objects against its objects.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]
Scheme = Literal["auto", "mosd", "ids"]
IOU = 0.5


@dataclass
class SceneScore:
    """Counts and IoUs of one labelled frame."""

    name: str
    objects: int
    segments: int
    found_mask: int
    found_box: int
    correct_mask: int
    correct_box: int
    over_segmented: int
    under_segmented: int
    ious: list[float] = field(default_factory=list)  # best mask IoU per ground-truth object

    def to_json(self) -> dict[str, object]:
        return {
            "scene": self.name,
            "objects": self.objects,
            "segments": self.segments,
            "found_mask": self.found_mask,
            "found_box": self.found_box,
            "correct_mask": self.correct_mask,
            "correct_box": self.correct_box,
            "over_segmented": self.over_segmented,
            "under_segmented": self.under_segmented,
            "mask_iou": [round(v, 4) for v in self.ious],
        }


def resolve_scheme(labels: IntArray, scheme: Scheme = "auto") -> Scheme:
    """``mosd`` or ``ids``: ``auto`` picks mosd when the labels look like it (see :func:`_looks_mosd`)."""
    if scheme == "auto":
        return "mosd" if _looks_mosd(labels) else "ids"
    return scheme


def scores_parts(labels: IntArray, scheme: Scheme = "auto", merge_parts: bool = False) -> bool:
    """Whether the ground truth is per geometric part (mOSD without ``merge_parts``): then the segmenter's
    parts (an object's pieces before they are joined: a mug's inside, a pot's handle) are scored, else
    its objects."""
    return resolve_scheme(labels, scheme) == "mosd" and not merge_parts


def ground_truth(labels: IntArray, scheme: Scheme = "auto", merge_parts: bool = False) -> IntArray:
    """Object ids per pixel (0 = no object: background, table or no depth) under a label scheme."""
    scheme = resolve_scheme(labels, scheme)
    if scheme == "ids":
        return labels.astype(np.int64)
    out = np.where(labels >= 10, labels, 0).astype(np.int64)
    return out // 10 if merge_parts else out


def _looks_mosd(labels: IntArray) -> bool:
    """mOSD when some pixel is table (1–9), some object (≥ 20), and no label is 10–19."""
    values = np.unique(labels)
    table, objects = np.any((values >= 1) & (values <= 9)), np.any(values >= 20)
    return bool(table and objects and not np.any((values >= 10) & (values < 20)))


def score_scene(name: str, truth: IntArray, predicted: IntArray, valid: npt.NDArray[np.bool_]) -> SceneScore:
    """Compare object ids ``truth`` with segment ids ``predicted`` (both 0 = none) on ``valid`` pixels."""
    t, p = truth[valid], predicted[valid]
    t_ids = [int(i) for i in np.unique(t) if i > 0]
    p_ids = [int(i) for i in np.unique(p) if i > 0]
    inter = _joint(t, p, t_ids, p_ids)
    t_area = np.array([np.count_nonzero(t == i) for i in t_ids], np.float64)
    p_area = np.array([np.count_nonzero(p == j) for j in p_ids], np.float64)
    union = t_area[:, None] + p_area[None, :] - inter
    iou = np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)
    box = _box_iou([_box(truth == i) for i in t_ids], [_box(predicted == j) for j in p_ids])
    share_p = np.divide(inter, p_area[None, :], out=np.zeros_like(inter), where=p_area[None, :] > 0)
    share_t = np.divide(inter, t_area[:, None], out=np.zeros_like(inter), where=t_area[:, None] > 0)
    best = iou.max(axis=1) if p_ids else np.zeros(len(t_ids))
    return SceneScore(
        name,
        len(t_ids),
        len(p_ids),
        int(np.sum(best >= IOU)),
        int(np.sum(box.max(axis=1) >= IOU)) if p_ids else 0,
        int(np.sum(iou.max(axis=0) >= IOU)) if t_ids else 0,
        int(np.sum(box.max(axis=0) >= IOU)) if t_ids and p_ids else 0,
        int(np.sum((share_p > 0.5).sum(axis=1) >= 2)),
        int(np.sum((share_t > 0.5).sum(axis=0) >= 2)),
        [float(v) for v in best],
    )


def _joint(t: IntArray, p: IntArray, t_ids: list[int], p_ids: list[int]) -> npt.NDArray[np.float64]:
    """Pixel counts of every (object, segment) pair, by one bincount over the pair index."""
    t_index = np.full(int(t.max(initial=0)) + 1, -1, np.int64)
    t_index[t_ids] = np.arange(len(t_ids))
    p_index = np.full(int(p.max(initial=0)) + 1, -1, np.int64)
    p_index[p_ids] = np.arange(len(p_ids))
    ti, pi = t_index[t], p_index[p]
    both = (ti >= 0) & (pi >= 0)
    counts = np.bincount(ti[both] * max(1, len(p_ids)) + pi[both], minlength=len(t_ids) * len(p_ids))
    return counts.reshape(len(t_ids), len(p_ids)).astype(np.float64)


def _box(mask: npt.NDArray[np.bool_]) -> tuple[int, int, int, int]:
    rows, cols = np.nonzero(mask.any(axis=1))[0], np.nonzero(mask.any(axis=0))[0]
    if len(rows) == 0:
        return 0, 0, 0, 0
    return int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1


Box = tuple[int, int, int, int]


def _box_iou(a: list[Box], b: list[Box]) -> npt.NDArray[np.float64]:
    out = np.zeros((len(a), len(b)))
    for i, (ax0, ay0, ax1, ay1) in enumerate(a):
        for j, (bx0, by0, bx1, by1) in enumerate(b):
            iw, ih = max(0, min(ax1, bx1) - max(ax0, bx0)), max(0, min(ay1, by1) - max(ay0, by0))
            union = (ax1 - ax0) * (ay1 - ay0) + (bx1 - bx0) * (by1 - by0) - iw * ih
            out[i, j] = iw * ih / union if union > 0 else 0.0
    return out


def summarise(scenes: list[SceneScore]) -> dict[str, float | int]:
    """Totals over scenes: recall, precision (mask and box), mean/median mask IoU, over/under counts."""
    objects = sum(s.objects for s in scenes)
    segments = sum(s.segments for s in scenes)
    ious = [v for s in scenes for v in s.ious]
    return {
        "scenes": len(scenes),
        "objects": objects,
        "segments": segments,
        "recall_mask": _ratio(sum(s.found_mask for s in scenes), objects),
        "precision_mask": _ratio(sum(s.correct_mask for s in scenes), segments),
        "recall_box": _ratio(sum(s.found_box for s in scenes), objects),
        "precision_box": _ratio(sum(s.correct_box for s in scenes), segments),
        "mean_mask_iou": round(float(np.mean(ious)), 4) if ious else 0.0,
        "median_mask_iou": round(float(np.median(ious)), 4) if ious else 0.0,
        "over_segmented": sum(s.over_segmented for s in scenes),
        "under_segmented": sum(s.under_segmented for s in scenes),
    }


def _ratio(num: int, den: int) -> float:
    return round(num / den, 4) if den else 0.0


def label_image(masks: list[npt.NDArray[np.bool_]], shape: tuple[int, int]) -> IntArray:
    """Segment k (1-based, in order) per pixel, 0 = background; a later mask never overwrites an earlier."""
    out = np.zeros(shape, np.int64)
    for k, mask in enumerate(masks, start=1):
        out[mask & (out == 0)] = k
    return out


def predicted_labels(candidates: Sequence[Any], shape: tuple[int, int], parts: bool) -> IntArray:
    """Segment ids per pixel of the usable candidates: their parts (``Candidate.parts``, or the whole
    mask when one part) when scoring against per-part ground truth, else one segment per object."""
    usable = [c for c in candidates if c.usable]
    masks = [m for c in usable for m in (c.parts or (c.mask,))] if parts else [c.mask for c in usable]
    return label_image(masks, shape)
