"""The project's own feature backbone: a small torchvision ResNet trained on synthetic base categories.

Why: no ImageNet weights can be downloaded here, and a randomly initialised ResNet's features point
almost all one way (docs/FEATURES.md). Part et al. give their robot base knowledge from another
dataset; likewise this backbone learns on the *base* categories of the synthetic catalogue
(corpora/scenes/base/), which are disjoint from the categories the robot is taught and evaluated on,
so no evaluation category is ever seen in training.

The training set is rendered views of base-category showings cut by the vision pipeline's own
preprocessing (``vision.preprocess.make_view`` on the ground-truth mask), both streams: the colour
crop and the surface-normals crop go through the same network (as the paper feeds both to the same
ResNet-50), labelled with the category. Randomisation: every session's lighting and location, extra
depth-sensor noise and pixel dropout before the normals are computed (fresh per variant), and per
step colour jitter (brightness, contrast, saturation, hue; colour stream only), random resized crops
and flips. Training is reproducible for a seed (fixed rendering seeds, torch and numpy seeded, one
deterministic order). The result is written as a float16 state dict with the architecture, input
size and the feature standardiser fitted on the (unaugmented) training views, which
``vision.features`` loads with ``torch.load(weights_only=True)``.

Rendered views are cached as compressed ``.npz`` (never pickle) keyed by the showing and the
catalogue's content, so training and evaluations render each showing once.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import logging
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from vision.depth_noise import KINECT
from vision.features import (
    IMAGENET_MEAN,
    IMAGENET_STD,
    SHIPPED_WEIGHTS,
    FeatureInput,
    ResNetConfig,
    ResNetExtractor,
    Standardizer,
    build_resnet,
)
from vision.frame import CameraIntrinsics, RGBDFrame

logger = logging.getLogger(__name__)


class BackboneError(RuntimeError):
    """Training cannot run (no base categories, too few views) or wrote nothing usable."""


# ------------------------------------------------------------------ rendered views of showings


@dataclass(frozen=True)
class RenderConfig:
    """How showings are rendered into views. 320x240 (half the head camera) keeps rendering at ~0.2 s
    a frame on CPU; the crops are resized to 224x224 by the preprocessing either way."""

    width: int = 320
    height: int = 240
    n_frames: int = 8
    seed: int = 0
    min_mask_pixels: int = 40


def render_intrinsics(config: RenderConfig) -> CameraIntrinsics:
    """The head camera's intrinsics scaled to the render resolution (same field of view)."""
    full = CameraIntrinsics.default()
    sx, sy = config.width / full.width, config.height / full.height
    return CameraIntrinsics(
        config.width,
        config.height,
        full.fx * sx,
        full.fy * sy,
        (config.width - 1) / 2,
        (config.height - 1) / 2,
    )


def object_extents(points: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """Sorted extents (m) of an object's 3-D points along their principal axes (2nd-98th percentile)."""
    pts = points[np.isfinite(points).all(axis=1)].astype(np.float64)
    if len(pts) < 4:
        return np.zeros(3, dtype=np.float32)
    centred = pts - pts.mean(axis=0)
    _, _, axes = np.linalg.svd(centred, full_matrices=False)
    proj = centred @ axes.T
    lo, hi = np.percentile(proj, [2, 98], axis=0)
    return np.sort(hi - lo)[::-1].astype(np.float32)


def frame_view(frame: RGBDFrame) -> FeatureInput | None:
    """The preprocessed view of the frame's ground-truth object mask, or None when too little is seen."""
    from vision.preprocess import PreprocessConfig, make_view

    mask = np.asarray(frame.metadata["mask"], dtype=bool)
    if mask.sum() < 8:
        return None
    view = make_view(frame, mask, 0, PreprocessConfig())
    return FeatureInput(view.color, view.normals, view.mask, object_extents(frame.points()[mask]))


def with_depth_noise(frame: RGBDFrame, rng: np.random.Generator, strength: float) -> RGBDFrame:
    """The frame with extra depth-sensor noise: axial Gaussian growing with z² (the Kinect model of
    vision.depth_noise, ``strength`` times stronger) and 3 % of the pixels dropped."""
    z = frame.depth.astype(np.float64)
    sigma = strength * KINECT.sigma(z)
    noisy = z + rng.normal(size=z.shape) * np.nan_to_num(sigma)
    noisy[rng.random(z.shape) < 0.03] = np.nan
    return dataclasses.replace(frame, depth=noisy.astype(np.float32))


@dataclass
class ViewSet:
    """Views of several showings with their metadata (one row per view)."""

    views: list[FeatureInput] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)
    instances: list[str] = field(default_factory=list)
    sessions: list[str] = field(default_factory=list)

    def extend(self, views: Sequence[FeatureInput], label: str, instance: str, session: str) -> None:
        self.views.extend(views)
        self.labels += [label] * len(views)
        self.instances += [instance] * len(views)
        self.sessions += [session] * len(views)


class ViewStore:
    """Renders showings into views once and keeps them as compressed ``.npz`` under ``root``."""

    def __init__(self, root: Path | str | None = None, config: RenderConfig | None = None) -> None:
        from vision.feature_cache import default_cache_dir

        self.root = Path(root) if root is not None else default_cache_dir().parent / "views"
        self.config = config or RenderConfig()

    def showing(
        self, category: str, instance: int, session: int, variants: int = 1
    ) -> list[list[FeatureInput]]:
        """Views of one showing, ``variants`` times: variant 0 as rendered, the others with fresh extra
        depth noise (training randomisation). The frames are rendered once for all variants."""
        paths = [self.root / f"{self._key(category, instance, session, v)}.npz" for v in range(variants)]
        cached = [_read_views(p) for p in paths]
        if all(c is not None for c in cached):
            return [c for c in cached if c is not None]
        rendered = self._render(category, instance, session, variants)
        for path, views in zip(paths, rendered, strict=True):
            _write_views(path, views)
        return rendered

    def collect(
        self,
        categories: Sequence[str],
        instances: Callable[[str], Sequence[int]],
        sessions: Sequence[int],
        variants: int = 1,
        progress: Callable[[int, int], None] | None = None,
    ) -> ViewSet:
        """Views of every (category, instance, session, variant), rendered or read from the store."""
        jobs = [(c, i, s) for c in categories for i in instances(c) for s in sessions]
        out = ViewSet()
        for n, (c, i, s) in enumerate(jobs, start=1):
            for views in self.showing(c, i, s, variants):
                out.extend(views, c, f"{c}/{i}", str(s))
            if progress is not None:
                progress(n, len(jobs))
        return out

    def _render(self, category: str, instance: int, session: int, variants: int) -> list[list[FeatureInput]]:
        from vision.synthetic.showing import render_showing

        cfg = self.config
        frames = render_showing(
            category,
            instance,
            session,
            n_frames=cfg.n_frames,
            seed=cfg.seed,
            intrinsics=render_intrinsics(cfg),
        )
        frames = [
            f for f in frames if np.count_nonzero(np.asarray(f.metadata["mask"])) >= cfg.min_mask_pixels
        ]
        out = []
        for variant in range(variants):
            rng = np.random.default_rng((cfg.seed, variant, instance, session, _stable(category)))
            views = []
            for frame in frames:
                view = frame_view(with_depth_noise(frame, rng, rng.uniform(1.0, 3.0)) if variant else frame)
                if view is not None:
                    views.append(view)
            out.append(views)
        return out

    def _key(self, category: str, instance: int, session: int, variant: int) -> str:
        return f"{category}-{instance}-{session}-v{variant}-{_catalog_digest(category, self.config)[:16]}"


def _stable(text: str) -> int:
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")


@functools.lru_cache(maxsize=256)
def _catalog_digest(category: str, config: RenderConfig) -> str:
    """Content hash of the category's definition, the shared scene files and the render settings:
    changing any of them re-renders that category's showings (and only those). The rendering and
    preprocessing *code* is not part of the key: after changing it, use a fresh ``--views-dir``."""
    from vision.synthetic.catalog import load_catalog, scenes_dir

    h = hashlib.sha256(repr(asdict(config)).encode())
    root = scenes_dir()
    source = load_catalog().category(category).source
    for path in [Path(source), *sorted(root.glob("*.yaml"))]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _read_views(path: Path) -> list[FeatureInput] | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            color, normals, mask, extents = data["color"], data["normals"], data["mask"], data["extents"]
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError) as exc:
        logger.warning("re-rendering unreadable view file %s: %s", path, exc)
        return None
    return [FeatureInput(color[i], normals[i], mask[i], extents[i]) for i in range(len(color))]


def _write_views(path: Path, views: Sequence[FeatureInput]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    size = views[0].color.shape[:2] if views else (224, 224)
    arrays = {
        "color": np.stack([v.color for v in views]) if views else np.zeros((0, *size, 3), np.uint8),
        "normals": np.stack([v.normals for v in views]) if views else np.zeros((0, *size, 3), np.uint8),
        "mask": np.stack([_mask(v) for v in views]) if views else np.zeros((0, *size), bool),
        "extents": np.stack([_extents(v) for v in views]) if views else np.zeros((0, 3), np.float32),
    }
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, **arrays)  # type: ignore[arg-type]
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _mask(view: FeatureInput) -> npt.NDArray[np.bool_]:
    return view.mask if view.mask is not None else np.ones(view.color.shape[:2], bool)


def _extents(view: FeatureInput) -> npt.NDArray[np.float32]:
    return view.extents if view.extents is not None else np.zeros(3, np.float32)


def base_reference_views(store: ViewStore, sessions: Sequence[int] = (1, 2, 3, 4)) -> list[FeatureInput]:
    """The first instance of every base category in every session: what standardisers are fitted on
    (never the evaluated categories)."""
    from vision.synthetic.catalog import load_catalog

    catalog = load_catalog()
    base = catalog.ids(base=True)
    if not base:
        raise BackboneError(f"no base categories in {catalog.root / 'base'} to fit a standardiser on")
    return store.collect(base, lambda c: [catalog.category(c).instances[0].id], sessions).views


# ------------------------------------------------------------------ training


@dataclass(frozen=True)
class TrainConfig:
    """Training of the shipped backbone; the defaults are what produced vision/weights/ (docs/FEATURES.md)."""

    architecture: str = "resnet10"
    input_size: int = 96
    epochs: int = 3
    batch_size: int = 64
    lr: float = 0.05
    momentum: float = 0.9
    weight_decay: float = 5e-4
    label_smoothing: float = 0.1
    variants: int = 2
    """Renderings of every showing: variant 0 as rendered, the others with fresh extra depth noise."""
    seed: int = 0
    threads: int = 1
    max_minutes: float = 40.0
    """Stop early (after the current epoch) when training (rendering excluded) has run this long."""
    render: RenderConfig = field(default_factory=RenderConfig)


@dataclass
class TrainReport:
    categories: list[str]
    images: int
    epochs_run: int
    seconds: float
    train_accuracy: list[float]
    output: str
    sha256: str
    bytes: int


def base_training_views(store: ViewStore, config: TrainConfig, log: Callable[[str], None]) -> ViewSet:
    """Every instance of every base category in every session, ``config.variants`` renderings each."""
    from vision.synthetic.catalog import load_catalog
    from vision.synthetic.scene import session_ids

    catalog = load_catalog()
    categories = catalog.ids(base=True)
    if len(categories) < 2:
        raise BackboneError(
            f"need at least 2 base categories in {catalog.root / 'base'}, found {len(categories)}"
        )
    sessions = session_ids(catalog)
    t0 = time.monotonic()

    def tick(done: int, total: int) -> None:
        if done % 10 == 0 or done == total:
            log(f"rendered {done}/{total} showings ({time.monotonic() - t0:.0f} s)")

    return store.collect(
        categories,
        lambda c: [i.id for i in catalog.category(c).instances],
        sessions,
        config.variants,
        progress=tick,
    )


def train_backbone(
    config: TrainConfig | None = None,
    output: Path | str = SHIPPED_WEIGHTS,
    store: ViewStore | None = None,
    views: ViewSet | None = None,
    log: Callable[[str], None] = logger.info,
) -> TrainReport:
    """Train on the base categories (or on ``views``) and write the backbone file to ``output``."""
    import torch

    config = config or TrainConfig()
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    start = time.monotonic()
    data = views or base_training_views(store or ViewStore(config=config.render), config, log)
    categories = sorted(set(data.labels))
    if len(categories) < 2 or len(data.views) < 2 * len(categories):
        raise BackboneError(
            f"too little training data: {len(data.views)} views of {len(categories)} categories"
        )
    images, targets, is_color = _training_tensors(data, categories, config.input_size)
    training_start = time.monotonic()
    model = build_resnet(config.architecture, "avg", num_classes=len(categories))
    optimiser = torch.optim.SGD(
        model.parameters(),
        lr=config.lr,
        momentum=config.momentum,
        weight_decay=config.weight_decay,
        nesterov=True,
    )
    steps = config.epochs * -(-len(images) // config.batch_size)
    schedule = torch.optim.lr_scheduler.OneCycleLR(
        optimiser, max_lr=config.lr, total_steps=steps, pct_start=0.15
    )
    loss_fn = torch.nn.CrossEntropyLoss(label_smoothing=config.label_smoothing)
    generator = torch.Generator().manual_seed(config.seed)
    accuracy: list[float] = []
    log(
        f"training {config.architecture} at {config.input_size} px "
        f"on {len(images)} images of {len(categories)} classes"
    )
    for epoch in range(config.epochs):
        model.train()
        order = torch.randperm(len(images), generator=generator)
        correct = 0
        for first in range(0, len(order), config.batch_size):
            idx = order[first : first + config.batch_size]
            x = _augment(images[idx], is_color[idx], config.input_size, generator)
            optimiser.zero_grad(set_to_none=True)
            logits = model(x)
            loss = loss_fn(logits, targets[idx])
            loss.backward()
            optimiser.step()
            schedule.step()
            correct += int((logits.argmax(1) == targets[idx]).sum())
        accuracy.append(correct / len(images))
        minutes = (time.monotonic() - training_start) / 60
        log(f"epoch {epoch + 1}/{config.epochs}: train accuracy {accuracy[-1]:.3f}, {minutes:.1f} min")
        if minutes > config.max_minutes and epoch + 1 < config.epochs:
            log(f"stopping after {epoch + 1} epochs: over the {config.max_minutes} min budget")
            break
    path = Path(output)
    save_backbone(model, config, categories, data, path, epochs_run=len(accuracy), train_accuracy=accuracy)
    blob = path.read_bytes()
    return TrainReport(
        categories,
        len(images),
        len(accuracy),
        time.monotonic() - start,
        accuracy,
        str(path),
        hashlib.sha256(blob).hexdigest(),
        len(blob),
    )


def _training_tensors(data: ViewSet, categories: list[str], size: int) -> tuple[Any, Any, Any]:
    """uint8 (2n, 3, S', S') images (colour crops then normals crops, at 1.15x the input side for
    random crops), their class indices and a colour/normals flag."""
    import torch
    from torch.nn.functional import interpolate

    side = round(size * 1.15)
    stacked = np.stack([v.color for v in data.views] + [v.normals for v in data.views])
    chunks = []
    for first in range(0, len(stacked), 256):
        x = torch.from_numpy(stacked[first : first + 256]).permute(0, 3, 1, 2).float()
        x = interpolate(x, size=(side, side), mode="bilinear", antialias=True)
        chunks.append(x.round().clamp(0, 255).to(torch.uint8))
    index = {c: i for i, c in enumerate(categories)}
    labels = torch.tensor([index[label] for label in data.labels] * 2)
    is_color = torch.tensor([True] * len(data.views) + [False] * len(data.views))
    return torch.cat(chunks), labels, is_color


def _augment(images: Any, is_color: Any, size: int, generator: Any) -> Any:
    """Random crop + flip for both streams; colour jitter and occasional greyscale for colour only."""
    import torch
    from torchvision.transforms.v2 import functional as tf

    n, _, side, _ = images.shape
    out = torch.empty((n, 3, size, size))
    offsets = torch.randint(0, side - size + 1, (n, 2), generator=generator)
    flips = torch.rand(n, generator=generator) < 0.5
    jitter = torch.rand((n, 4), generator=generator)
    for k in range(n):
        y, x = int(offsets[k, 0]), int(offsets[k, 1])
        img = images[k, :, y : y + size, x : x + size].float() / 255.0
        if is_color[k]:
            img = tf.adjust_brightness(img, 0.6 + 0.8 * float(jitter[k, 0]))
            img = tf.adjust_contrast(img, 0.6 + 0.8 * float(jitter[k, 1]))
            img = tf.adjust_saturation(img, 0.5 + 1.0 * float(jitter[k, 2]))
            img = tf.adjust_hue(img, 0.1 * (float(jitter[k, 3]) - 0.5))
        if flips[k]:
            # a flip mirrors the normals' x component too, so geometry stays consistent
            img = img.flip(-1)
            if not is_color[k]:
                img[0] = 1.0 - img[0]
        out[k] = img
    mean = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    return (out - mean) / std


def save_backbone(
    model: Any,
    config: TrainConfig,
    categories: list[str],
    data: ViewSet,
    path: Path,
    epochs_run: int,
    train_accuracy: list[float],
) -> None:
    """float16 weights without the classifier, plus the standardiser fitted on the training views."""
    import torch

    state = {
        k: v.half() if v.is_floating_point() else v
        for k, v in model.state_dict().items()
        if not k.startswith("fc.")
    }
    blob: dict[str, Any] = {
        "architecture": config.architecture,
        "input_size": config.input_size,
        "standardizer_pooling": "max",
        "state_dict": state,
        "meta": {
            "trained_on": ",".join(categories),
            "images": 2 * len(data.views),
            "epochs": epochs_run,
            "final_train_accuracy": float(train_accuracy[-1]),
            "seed": config.seed,
            "config": repr(config),
        },
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    os.close(fd)
    try:
        torch.save(blob, tmp)
        stats = _fit_standardizer(Path(tmp), config, data)
        blob["feature_mean"] = torch.from_numpy(stats.mean)
        blob["feature_std"] = torch.from_numpy(stats.std)
        torch.save(blob, tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; the shipped file is read by everyone
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _fit_standardizer(weights: Path, config: TrainConfig, data: ViewSet) -> Standardizer:
    """Feature statistics of the max-pooled extractor (the default pooling) on the training views."""
    rng = np.random.default_rng(config.seed)
    sample = rng.choice(len(data.views), size=min(len(data.views), 1500), replace=False)
    extractor = ResNetExtractor(
        ResNetConfig(architecture=config.architecture, weights=str(weights), pooling="max", device="cpu")
    )
    return Standardizer.fit(extractor.extract_raw([data.views[i] for i in sample]))
