"""``apprentice backbone train|info``: train the shipped feature backbone, or describe a weights file."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("backbone", help="train or describe the feature backbone (vision/weights/)")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    train = actions.add_parser("train", help="train the small ResNet on the synthetic base categories")
    train.add_argument("--out", type=Path, default=None, help="weights file (default: the shipped one)")
    train.add_argument("--epochs", type=int, default=None, help="epochs (default from TrainConfig)")
    train.add_argument("--input-size", type=int, default=None, help="training resolution in pixels")
    train.add_argument("--frames", type=int, default=None, help="frames rendered per showing")
    train.add_argument("--variants", type=int, default=None, help="renderings per showing (depth noise)")
    train.add_argument("--seed", type=int, default=0, help="seed (training is reproducible for a seed)")
    train.add_argument("--threads", type=int, default=1, help="torch CPU threads (the machine is shared)")
    train.add_argument("--max-minutes", type=float, default=None, help="stop after the epoch past this")
    train.add_argument("--views-dir", type=Path, default=None, help="rendered-view store (default cache)")
    train.add_argument("--json", action="store_true", help="print one JSON object")
    train.set_defaults(func=_train)
    std = actions.add_parser(
        "standardize", help="fit and ship a feature standardiser for weights that carry none (e.g. random)"
    )
    std.add_argument("--features", default="random", help="random (default), imagenet or a weights file")
    std.add_argument("--architecture", default=None, help="resnet10/18/34/50")
    std.add_argument("--pooling", choices=("avg", "max"), default="max")
    std.add_argument("--views-dir", type=Path, default=None, help="rendered-view store (default cache)")
    std.set_defaults(func=_standardize)
    info = actions.add_parser("info", help="architecture, source, sha256 and training notes of weights")
    info.add_argument(
        "--features", default="default", help="default, lite0, shipped, random, imagenet or a file"
    )
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(func=_info)


def _train(args: argparse.Namespace) -> int:
    import dataclasses

    from bridge.console import console, print_json, print_table
    from vision.backbone import BackboneError, RenderConfig, TrainConfig, ViewStore, train_backbone
    from vision.features import SHIPPED_WEIGHTS

    defaults = TrainConfig()
    render = RenderConfig(n_frames=args.frames or defaults.render.n_frames)
    config = dataclasses.replace(
        defaults,
        epochs=args.epochs or defaults.epochs,
        input_size=args.input_size or defaults.input_size,
        variants=args.variants or defaults.variants,
        seed=args.seed,
        threads=args.threads,
        max_minutes=args.max_minutes or defaults.max_minutes,
        render=render,
    )
    try:
        report = train_backbone(
            config, args.out or SHIPPED_WEIGHTS, store=ViewStore(args.views_dir, render), log=console.log
        )
    except BackboneError as exc:
        print(f"apprentice backbone train: {exc}", file=sys.stderr)
        return 2
    result = dataclasses.asdict(report)
    if args.json:
        print_json(result)
    else:
        print_table("backbone train", result)
    return 0


def _info(args: argparse.Namespace) -> int:
    from bridge.console import print_json, print_table
    from vision.features import FeatureError, make_extractor

    try:
        extractor = make_extractor(args.features)
    except FeatureError as exc:
        print(f"apprentice backbone info: {exc}", file=sys.stderr)
        return 2
    result = extractor.describe()
    weights = getattr(extractor, "weights", None)
    if weights is not None:
        result["meta"] = weights.meta
    if args.json:
        print_json(result)
    else:
        print_table("backbone", result)
    return 0


def _standardize(args: argparse.Namespace) -> int:
    from bridge.console import print_json
    from vision.backbone import BackboneError, ViewStore, base_reference_views
    from vision.feature_cache import FeatureCache
    from vision.features import FeatureError, Standardizer, make_extractor, standardizer_path

    overrides = {
        "pooling": args.pooling,
        **({"architecture": args.architecture} if args.architecture else {}),
    }
    try:
        extractor = make_extractor(args.features, **overrides)
        extractor.standardizer = None
        raw = FeatureCache().extract_raw(extractor, base_reference_views(ViewStore(args.views_dir)))
    except (FeatureError, BackboneError) as exc:
        print(f"apprentice backbone standardize: {exc}", file=sys.stderr)
        return 2
    path = standardizer_path(extractor)
    Standardizer.fit(raw).save(path, extractor.identity)
    print_json({"standardizer": str(path), "identity": extractor.identity, "views": len(raw)})
    return 0
