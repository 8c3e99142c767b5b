"""``apprentice eval PROTOCOL``: incremental, teacher, openset, forgetting and fewview.

The data (``--data``) is the synthetic corpus (vision.synthetic: the main categories, every
instance, the four sessions), rendered once into preprocessed views (vision.backbone.ViewStore), or
``images:DIR``, a folder of real object views (vision.sources.images.read_view_folder: a lab's own
captures, or COIL-100). Views are turned into features by the chosen extractor through the feature
cache and handed to gwr.evaluation as plain arrays. Results are printed (a table,
or one JSON object with ``--json``) and written to ``--out`` as JSON and PNG plots.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

logger = logging.getLogger(__name__)
PROTOCOLS = ("incremental", "teacher", "openset", "forgetting", "fewview", "oneshot")


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("eval", help="run an evaluation protocol on the synthetic corpus")
    protocols = parser.add_subparsers(dest="protocol", metavar="PROTOCOL", required=True)
    helps = {
        "incremental": "incremental accuracy as Part et al. Sec. IV-C (sequential and shuffled)",
        "teacher": "simulated teacher of the open-ended protocol (TLC, QCI, AIC, GCA, APA)",
        "openset": "AUROC and accuracy/unknown trade-off with never-taught categories",
        "forgetting": "accuracy on the first-learned categories after learning all others",
        "fewview": "each category taught from 4 random views, every other view recognised alone",
        "oneshot": "open set of a class taught once: same category accepted vs others rejected",
    }
    for name in PROTOCOLS:
        sub = protocols.add_parser(name, help=helps[name])
        add_corpus_arguments(sub)
        sub.add_argument("--runs", type=int, default=10, help="runs (random orders / splits), default 10")
        sub.add_argument("--seed", type=int, default=0, help="seed of the runs")
        sub.add_argument(
            "--out",
            type=Path,
            default=None,
            help="folder for JSON and PNG (default $APPRENTICE_STATE_DIR/eval)",
        )
        sub.add_argument("--no-plots", action="store_true", help="write the JSON only")
        sub.add_argument("--json", action="store_true", help="print one JSON object")
        sub.set_defaults(func=_handle)
    from bridge.commands import eval_segmentation

    eval_segmentation.register(protocols)


def add_corpus_arguments(parser: argparse.ArgumentParser) -> None:
    """Which data and which features (shared with ``apprentice bench features``)."""
    parser.add_argument(
        "--data",
        default="synthetic",
        help="synthetic (the rendered corpus, default) or images:DIR: DIR/<category>/<instance>/<view>.png "
        "(optional <view>.depth.png 16-bit mm, <view>.mask.png) or COIL-100's objN__ANGLE.png",
    )
    parser.add_argument(
        "--features",
        default="default",
        help="default (= lite0: ImageNet EfficientNet-Lite0 colour + shipped resnet10 normals), lite0, "
        "shipped, random, imagenet, handmade, or a weights file",
    )
    parser.add_argument("--architecture", default=None, help="resnet10/18/34/50 (default: the weights')")
    parser.add_argument(
        "--pooling", choices=("avg", "max"), default="max", help="global pooling (default max)"
    )
    parser.add_argument(
        "--input-size", type=int, default=None, help="ResNet input side (default: the weights')"
    )
    parser.add_argument(
        "--color-weight", type=float, default=None, help="lite0: share of the colour stream (default 0.7)"
    )
    parser.add_argument(
        "--color-norm",
        choices=("half", "imagenet"),
        default=None,
        help="lite0: colour input mean/std 0.5 (default) or ImageNet's",
    )
    parser.add_argument(
        "--standardize",
        choices=("base", "self", "none"),
        default="base",
        help="when the weights carry no standardiser: fit mean/std on the base categories (default) or on "
        "the evaluated views themselves; none: raw features, even if the weights file carries one",
    )
    parser.add_argument("--categories", default=None, help="comma-separated subset of the main categories")
    parser.add_argument(
        "--instances", type=int, default=None, help="at most this many instances per category"
    )
    parser.add_argument("--sessions", default="1,2,3,4", help="comma-separated session ids (default 1,2,3,4)")
    parser.add_argument("--frames", type=int, default=8, help="frames rendered per showing (default 8)")
    parser.add_argument("--resolution", default="320x240", help="render size WxH (default 320x240)")
    parser.add_argument("--views-dir", type=Path, default=None, help="rendered-view store (default cache)")
    parser.add_argument("--cache-dir", type=Path, default=None, help="feature cache (default cache)")


def _handle(args: argparse.Namespace) -> int:
    from bridge.console import print_json, print_table

    try:
        corpus = load_corpus(args)
    except (ValueError, RuntimeError, OSError, LookupError) as exc:
        print(f"apprentice eval: {exc}", file=sys.stderr)
        return 2
    start = time.monotonic()
    result = run_protocol(args.protocol, corpus["data"], args.runs, args.seed)
    result = {
        "protocol": args.protocol,
        "features": corpus["features"],
        "corpus": corpus["summary"],
        "seconds": {"features": corpus["seconds"], "protocol": round(time.monotonic() - start, 2)},
        **result,
    }
    from bridge.paths import eval_dir

    args.out = args.out or eval_dir()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / f"{args.protocol}.json").write_text(json.dumps(result, indent=1, default=_plain) + "\n")
    if not args.no_plots:
        result["plots"] = [str(p) for p in write_plots(args.protocol, result, args.out)]
    if args.json:
        print_json(result)
    else:
        print_table(f"eval {args.protocol}", _summary(args.protocol, result))
    return 0


def load_corpus(args: argparse.Namespace) -> dict[str, Any]:
    """Render (or read) the views, extract features through the cache, wrap them for gwr.evaluation."""
    from gwr.evaluation import FeatureSet
    from vision.backbone import RenderConfig, ViewStore, base_reference_views
    from vision.feature_cache import FeatureCache
    from vision.features import Standardizer, collinearity, make_extractor

    start = time.monotonic()
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    store = ViewStore(args.views_dir, RenderConfig(width=width, height=height, n_frames=args.frames))
    views, sessions = _views(args, store)
    if not views.views:
        raise ValueError("the selected showings produced no views")
    overrides: dict[str, Any] = {"pooling": args.pooling}
    if args.architecture:
        overrides["architecture"] = args.architecture
    if args.input_size:
        overrides["input_size"] = args.input_size
    if args.color_weight is not None:
        overrides["color_weight"] = args.color_weight
    if args.color_norm:
        overrides["color_norm"] = args.color_norm
    extractor = (
        make_extractor("handmade")
        if args.features == "handmade"
        else make_extractor(args.features, **overrides)
    )
    logger.info("features: %s", extractor.describe())
    cache = FeatureCache(args.cache_dir)
    if args.standardize == "none":
        extractor.standardizer = None
    elif extractor.standardizer is None:
        reference = views.views if args.standardize == "self" else base_reference_views(store, sessions)
        extractor.standardizer = Standardizer.fit(cache.extract_raw(extractor, reference))
    features = cache(extractor, views.views)
    data = FeatureSet.build(features, views.labels, views.instances, views.sessions)
    return {
        "data": data,
        "features": {
            **extractor.describe(),
            "cache_hits": cache.stats.hits,
            "cache_misses": cache.stats.misses,
        },
        "summary": {
            "data": args.data,
            "categories": len(data.classes),
            "showings": len(data.showings()),
            "views": len(data.labels),
            "sessions": sessions,
            "frames_per_showing": args.frames,
            "collinearity": collinearity(features),
        },
        "seconds": round(time.monotonic() - start, 2),
    }


def _views(args: argparse.Namespace, store: Any) -> tuple[Any, list[int]]:
    """The views of ``--data`` (with ``--categories`` / ``--instances`` applied) and their sessions."""
    from vision.sources.images import read_view_folder
    from vision.synthetic.catalog import load_catalog

    wanted = set(args.categories.split(",")) if args.categories else None
    if args.data.startswith("images:"):
        views = read_view_folder(Path(args.data.removeprefix("images:")).expanduser(), wanted, log_every=10)
        return views, sorted({int(s) for s in views.sessions})
    if args.data != "synthetic":
        raise ValueError(f"--data must be synthetic or images:DIR, got {args.data!r}")
    catalog = load_catalog()
    names = sorted(wanted) if wanted else catalog.ids()
    sessions = [int(s) for s in args.sessions.split(",")]

    def instances(category: str) -> list[int]:
        ids = [i.id for i in catalog.category(category).instances]
        return ids[: args.instances] if args.instances else ids

    return store.collect(names, instances, sessions), sessions


def run_protocol(protocol: str, data: Any, runs: int, seed: int) -> dict[str, Any]:
    from gwr import Learner, LearnerConfig
    from gwr.evaluation import (
        FewViewConfig,
        ForgettingConfig,
        IncrementalConfig,
        OneShowingConfig,
        OpenSetConfig,
        TeacherConfig,
        few_view,
        forgetting,
        incremental_accuracy,
        one_showing,
        open_set,
        simulated_teacher,
    )

    def make_learner() -> Learner:
        return Learner(LearnerConfig())

    if protocol == "incremental":
        cfg = IncrementalConfig(runs=runs, seed=seed)
        return {
            order: incremental_accuracy(data, make_learner, order, cfg)
            for order in ("sequential", "shuffled")
        }
    if protocol == "teacher":
        return simulated_teacher(data, make_learner, TeacherConfig(runs=runs, seed=seed))
    if protocol == "openset":
        return open_set(data, make_learner, OpenSetConfig(runs=runs, seed=seed))
    if protocol == "fewview":
        return few_view(data, make_learner, FewViewConfig(runs=runs, seed=seed))
    if protocol == "oneshot":
        return one_showing(data, make_learner, OneShowingConfig(seed=seed))
    return forgetting(data, make_learner, ForgettingConfig(runs=runs, seed=seed))


def write_plots(protocol: str, result: dict[str, Any], out: Path) -> list[Path]:
    from gwr import plots

    info = result["features"]
    name = f"{info.get('architecture', info['extractor'])} ({info['weights_source']})"
    if protocol == "incremental":
        orders = {k: result[k] for k in ("sequential", "shuffled")}
        return [plots.plot_incremental(orders, out / "incremental.png", title=f"features: {name}")]
    if protocol == "teacher":
        return [plots.plot_teacher(result, out / "teacher.png")]
    if protocol == "openset":
        return [plots.plot_openset(result, out / "openset.png")]
    if protocol in ("fewview", "oneshot"):
        return []
    return [plots.plot_forgetting(result, out / "forgetting.png")]


def _summary(protocol: str, result: dict[str, Any]) -> dict[str, Any]:
    head = {"features": result["features"]["weights_source"], "views": result["corpus"]["views"]}
    if protocol == "incremental":
        return {
            **head,
            **{
                f"{o} final": f"{result[o]['final_mean']:.3f} ± {result[o]['final_std']:.3f}"
                for o in ("sequential", "shuffled")
            },
        }
    if protocol == "teacher":
        return {**head, **{k: round(result[k], 3) for k in ("TLC", "QCI", "AIC", "GCA", "APA")}}
    if protocol == "openset":
        return {**head, "AUROC": result["auroc_mean"], **result["operating_point"]}
    if protocol == "fewview":
        return {**head, **{k: round(result[k], 3) for k in ("accuracy_mean", "open_accuracy_mean")}}
    if protocol == "oneshot":
        point = {f"default rule: {k}": round(v, 3) for k, v in result["operating_point"].items()}
        return {
            **head,
            "AUROC": round(result["auroc"], 4),
            "equal-error cut-off": round(result["equal_error_cutoff"], 3),
            "equal-error rate": round(result["equal_error_rate"], 3),
            **point,
        }
    return {**head, **{k: round(result[k], 3) for k in ("before_mean", "after_mean", "drop_mean")}}


def _plain(obj: Any) -> Any:
    if hasattr(obj, "tolist"):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
