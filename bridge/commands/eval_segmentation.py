"""``apprentice eval segmentation FILE... [--json]``: score the segmenter on labelled PCD captures.

Each FILE is a PCD with a ``label`` field (the mOSD scheme or plain object ids, see vision.scoring). The
frame is segmented exactly as ``apprentice vision segment`` does; per scene and in total it prints
recall and precision at IoU ≥ 0.5 (mask and box), mean/median mask IoU and over-/under-segmentation
counts. A file that cannot be read, or has no labels, is an error entry (exit status 1), never a traceback.
"""

from __future__ import annotations

import argparse
import time
from typing import Any


def register(protocols: argparse._SubParsersAction) -> None:
    sub = protocols.add_parser("segmentation", help="recall/precision/IoU of the segmenter on labelled PCDs")
    sub.add_argument("files", nargs="+", metavar="FILE", help="PCD files with a label field")
    sub.add_argument(
        "--scheme",
        choices=("auto", "mosd", "ids"),
        default="auto",
        help="label scheme: mosd (1-9 table, 20-29 first object, ...), ids (0 none, else object), "
        "auto (mosd when table labels 1-9 and no 10-19 are present)",
    )
    sub.add_argument(
        "--merge-parts",
        action="store_true",
        help="mosd: one ground-truth object per object (label // 10) instead of one per disjoint part",
    )
    sub.add_argument("--json", action="store_true", help="print one JSON object")
    sub.set_defaults(func=_handle)


def _handle(args: argparse.Namespace) -> int:
    from bridge.console import print_json, print_table
    from vision.scoring import summarise

    scenes, errors = [], []
    for path in args.files:
        scored = _score_file(path, args.scheme, args.merge_parts)
        if isinstance(scored, str):
            errors.append({"file": path, "status": "error", "message": scored})
        else:
            scenes.append(scored)
    total = summarise([s for s, _ in scenes])
    total["median_ms"] = round(sorted(ms for _, ms in scenes)[len(scenes) // 2], 1) if scenes else 0.0
    if args.json:
        rows = [s.to_json() | {"ms": ms} for s, ms in scenes]
        print_json({"scenes": rows, "errors": errors, "total": total})
    else:
        for score, ms in scenes:
            row = {k: v for k, v in score.to_json().items() if k not in ("scene", "mask_iou")}
            print_table(score.name, row | {"ms": ms})
        for error in errors:
            print_table(str(error["file"]), {"error": error["message"]})
        print_table("total", total)
    return 1 if errors else 0


def _score_file(path: str, scheme: Any, merge_parts: bool) -> tuple[Any, float] | str:
    """(SceneScore, segmentation ms) or the reason the file cannot be scored."""
    import numpy as np

    from vision.scoring import ground_truth, predicted_labels, score_scene, scores_parts
    from vision.segment import segment
    from vision.sources.pcd import PCDError, read_pcd

    try:
        frame = read_pcd(path)
    except PCDError as exc:
        return str(exc)
    labels = frame.metadata.get("labels")
    if not isinstance(labels, np.ndarray):
        return f"{path}: no label field to score against"
    start = time.perf_counter()
    result = segment(frame)
    ms = round((time.perf_counter() - start) * 1000.0, 1)
    # ground truth per part (mOSD): the parts of each object; per object: the objects
    predicted = predicted_labels(result.candidates, frame.shape, scores_parts(labels, scheme, merge_parts))
    truth = ground_truth(labels, scheme, merge_parts)
    return score_scene(frame.frame_id, truth, predicted, labels > 0), ms
