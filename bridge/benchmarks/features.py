"""``apprentice bench features``: views per second of each feature extractor, on CPU and on CUDA.

One view is both 224x224 crops (colour and surface normals), so a ResNet extractor runs two images
per view. Random uint8 crops are used: the speed of a ResNet does not depend on the pixels.

Per extractor: ``ms_per_view`` over ``--views`` views in batches of ``--batch-size``;
``showing_ms``, one 30-view showing in one batch (what a collection costs when extracted at its
end); ``tail_ms``, the last batch of a showing extracted while it is collected
(vision.streaming.BackgroundExtraction, 4 views): what remains between the 30th view and the
features when extraction keeps up with the views.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

NAME = "features"
HELP = "feature extraction speed (views/s) per extractor, on CPU and on CUDA where present"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--views", type=int, default=32, help="views per measurement (default 32)")
    parser.add_argument("--batch-size", type=int, default=16, help="views per forward pass (default 16)")
    parser.add_argument(
        "--extractors",
        default="lite0,shipped,random-resnet18,handmade",
        help="comma-separated: lite0 (the default), shipped, random-ARCH, imagenet, handmade",
    )


def run(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    from vision.features import FeatureError, FeatureInput, make_extractor

    rng = np.random.default_rng(0)
    views = [
        FeatureInput(
            rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),
            rng.integers(0, 256, (224, 224, 3), dtype=np.uint8),
        )
        for _ in range(args.views)
    ]
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    result: dict[str, Any] = {
        "views": args.views,
        "batch_size": args.batch_size,
        "torch_threads": torch.get_num_threads(),
    }
    for spec in args.extractors.split(","):
        for device in devices if spec != "handmade" else ["cpu"]:
            try:
                extractor = _build(spec, device, args.batch_size, make_extractor)
            except FeatureError as exc:
                result[f"{spec}/{device}"] = {"skipped": str(exc)}
                continue
            extractor(views[: min(4, len(views))])  # warm-up (allocations, cuDNN autotuning)
            start = time.perf_counter()
            extractor(views)
            if device == "cuda":
                torch.cuda.synchronize()
            seconds = time.perf_counter() - start
            showing = _timed(extractor, (views * 30)[:30], device)
            tail = _timed(extractor, views[:4], device)
            info = extractor.describe()
            result[f"{spec}/{device}"] = {
                "views_per_s": round(args.views / seconds, 2),
                "ms_per_view": round(1000 * seconds / args.views, 2),
                "showing_ms": round(1000 * showing, 1),
                "tail_ms": round(1000 * tail, 1),
                "architecture": info.get("architecture", info["extractor"]),
                "input_size": info.get("input_size"),
                "dim": info["dim"],
            }
    return result


def _timed(extractor: Any, views: list[Any], device: str) -> float:
    import torch

    start = time.perf_counter()
    extractor(views)
    if device == "cuda":
        torch.cuda.synchronize()
    return time.perf_counter() - start


def _build(spec: str, device: str, batch_size: int, make_extractor: Any) -> Any:
    if spec == "handmade":
        return make_extractor("handmade")
    if spec.startswith("random-"):
        return make_extractor(
            "random", architecture=spec.split("-", 1)[1], device=device, batch_size=batch_size
        )
    return make_extractor(spec, device=device, batch_size=batch_size)
