"""View features for learning and recognition: two ResNet streams (colour crop, surface-normals crop).

As in Part et al. (Sec. III-C 3) the 224x224 colour crop and the surface-normals crop each go
through the same torchvision ResNet with its classifier removed; the two pooled vectors are
concatenated. Which weights the ResNet carries matters more than anything else here:

* ``imagenet``: torchvision's ImageNet weights through the weights API, the paper's choice. They are
  only used when already in the local torch cache (``torch.hub.get_dir()/checkpoints``): nothing is
  ever downloaded behind the user's back.
* a path: a state dict (or a file written by ``apprentice backbone train``) the user names.
* ``shipped``: the small ResNet the project trains itself on synthetic base categories
  (vision/backbone.py), shipped in vision/weights/; the default until real photographs were
  measured. Its normals stream stays in the default.
* ``lite0`` (the default): the ImageNet EfficientNet-Lite0 colour stream with the shipped normals
  stream (vision/efficientnet.py), chosen by measurement (docs/FEATURES.md).
* ``random``: seeded random initialisation, the measured baseline. Its features are nearly collinear
  (mean pairwise cosine ~0.99), so it is only usable with max-pooling and feature standardisation.

A hand-made baseline (colour histogram + 3-D extents) sits behind the same interface so that the
evaluation protocols can compare all of them on equal terms.

Features come out raw from ``extract_raw`` (what the cache stores) and standardised by ``__call__``
when the extractor carries a :class:`Standardizer` (per-dimension mean/std fitted on base
categories): centring removes the direction every random-init feature shares.
"""

from __future__ import annotations

import hashlib
import logging
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    import torch

logger = logging.getLogger(__name__)

Pooling = Literal["avg", "max"]
SHIPPED_WEIGHTS = Path(__file__).parent / "weights" / "apprentice_resnet10.pt"
DEFAULT_FEATURES = "lite0"
"""What ``default`` means: chosen by measurement on real photographs (COIL-100) and the synthetic
protocols together (docs/FEATURES.md): the ImageNet EfficientNet-Lite0 colour stream beside the
shipped resnet10 normals stream (vision/efficientnet.py)."""
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
LITE0_NAMES = ("lite0", "efficientnet-lite0")
"""``--features`` names of the ImageNet EfficientNet-Lite0 colour + shipped resnet10 normals extractor."""
ARCHITECTURES = ("resnet10", "resnet18", "resnet34", "resnet50")
FloatArray = npt.NDArray[np.float32]


class FeatureError(ValueError):
    """Bad input to, or an unusable configuration of, a feature extractor."""


class WeightsUnavailableError(FeatureError):
    """The requested weights are not on this machine (they are never downloaded implicitly)."""


@dataclass(frozen=True)
class FeatureInput:
    """What the extractors read from one preprocessed view (vision.preprocess.View fits this).

    ``mask`` marks object pixels of the crops (the hand-made baseline histograms only those);
    ``extents`` are the object's sorted 3-D extents in metres, when the pipeline measured them.
    ``depth_measured`` is False only for a view that came without any depth (a photograph, e.g.
    COIL-100): its ``normals`` crop is then a flat stand-in, not a measurement, and the default
    extractor leaves it out (vision.efficientnet). Every RGB-D frame (camera, recording, render)
    keeps the default True: missing depth pixels inside a measured frame are not "no depth".
    """

    color: npt.NDArray[np.uint8]
    normals: npt.NDArray[np.uint8]
    mask: npt.NDArray[np.bool_] | None = None
    extents: npt.NDArray[np.float32] | None = None
    depth_measured: bool = True

    def __post_init__(self) -> None:
        for name in ("color", "normals"):
            image = getattr(self, name)
            if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim != 3:
                raise FeatureError(f"{name} must be a uint8 (H, W, 3) image, got {_describe(image)}")
            if image.shape[2] != 3 or min(image.shape[:2]) < 8:
                raise FeatureError(f"{name} must be (H >= 8, W >= 8, 3), got {image.shape}")
        if self.mask is not None and self.mask.shape != self.color.shape[:2]:
            raise FeatureError(f"mask {self.mask.shape} does not match the crop {self.color.shape[:2]}")
        if self.extents is not None and np.shape(self.extents) != (3,):
            raise FeatureError(f"extents must be 3 numbers in metres, got shape {np.shape(self.extents)}")

    @classmethod
    def from_view(cls, view: Any) -> FeatureInput:
        """Adapt any object with ``color`` and ``normals`` (and optionally ``mask``, ``extents``,
        ``depth_measured``)."""
        extents = getattr(view, "extents", None)
        mask = getattr(view, "mask", None)
        return cls(
            color=view.color,
            normals=view.normals,
            mask=None if mask is None else np.asarray(mask, dtype=bool),
            extents=None if extents is None else np.sort(np.asarray(extents, dtype=np.float32))[::-1].copy(),
            depth_measured=bool(getattr(view, "depth_measured", True)),
        )

    def digest(self) -> str:
        """sha256 over everything an extractor may read: the cache key of this view.

        A view without depth hashes one marker more; an RGB-D view's key is what it always was, so
        its cached features stay valid.
        """
        h = hashlib.sha256()
        for part in (self.color, self.normals, self.mask, self.extents):
            if part is None:
                h.update(b"-")
                continue
            array = np.ascontiguousarray(part)
            h.update(f"{array.dtype.str}{array.shape}".encode())
            h.update(array.tobytes())
        if not self.depth_measured:
            h.update(b"no-depth")
        return h.hexdigest()


@dataclass
class Standardizer:
    """Per-dimension standardisation ``(x - mean) / std``, fitted on base-category features."""

    mean: FloatArray
    std: FloatArray

    @classmethod
    def fit(cls, features: npt.ArrayLike, min_std: float = 1e-6) -> Standardizer:
        x = np.asarray(features, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] < 2:
            raise FeatureError(f"need at least 2 feature rows to fit a standardiser, got shape {x.shape}")
        if not np.isfinite(x).all():
            raise FeatureError("features missing a stream (views without depth) cannot fit a standardiser")
        std = np.maximum(x.std(axis=0), min_std)
        return cls(mean=x.mean(axis=0).astype(np.float32), std=std.astype(np.float32))

    def __call__(self, features: FloatArray) -> FloatArray:
        if features.shape[-1] != self.mean.shape[0]:
            raise FeatureError(f"standardiser is {self.mean.shape[0]}-d, features are {features.shape[-1]}-d")
        return ((features - self.mean) / self.std).astype(np.float32)

    def digest(self) -> str:
        return hashlib.sha256(self.mean.tobytes() + self.std.tobytes()).hexdigest()

    def save(self, path: Path, identity: str) -> None:
        """Plain ``.npz`` (no pickle) with the identity of the features it standardises."""
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, mean=self.mean, std=self.std, identity=np.array(identity))

    @classmethod
    def load(cls, path: Path, identity: str) -> Standardizer:
        try:
            with np.load(path, allow_pickle=False) as data:
                stored, mean, std = str(data["identity"]), data["mean"], data["std"]
        except (OSError, ValueError, KeyError) as exc:
            raise FeatureError(f"{path} is not a standardiser file: {exc}") from exc
        if stored != identity:
            raise FeatureError(f"{path} standardises {stored}, not {identity}")
        return cls(mean.astype(np.float32), std.astype(np.float32))


class FeatureExtractor(ABC):
    """Views in, one float32 vector per view out. ``name`` + ``weights_sha256`` identify the features."""

    name: str
    weights_sha256: str
    dim: int
    standardizer: Standardizer | None = None

    @abstractmethod
    def extract_raw(self, views: Sequence[FeatureInput]) -> FloatArray:
        """(n, dim) raw features; what the feature cache stores."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """Architecture, weights source and sha256, device: what is stated once at start-up."""

    def standardize(self, raw: FloatArray) -> FloatArray:
        return raw if self.standardizer is None else self.standardizer(raw)

    def __call__(self, views: Sequence[FeatureInput]) -> FloatArray:
        return self.standardize(self.extract_raw(views))

    @property
    def identity(self) -> str:
        """Backbone id recorded with learned memories: features from different ids do not mix."""
        suffix = "" if self.standardizer is None else f"+std{self.standardizer.digest()[:8]}"
        return f"{self.name}@{self.weights_sha256[:16]}{suffix}"


def extract_in_batches(
    views: Sequence[FeatureInput], batch_size: int, dim: int, run: Callable[[Sequence[FeatureInput]], Any]
) -> FloatArray:
    """``run`` on each batch of ``views`` under ``torch.inference_mode``: the rows, float32 (n, dim)."""
    import torch

    if not views:
        return np.zeros((0, dim), dtype=np.float32)
    with torch.inference_mode():
        out = [np.asarray(run(views[i : i + batch_size])) for i in range(0, len(views), batch_size)]
    return np.concatenate(out).astype(np.float32)


@dataclass(frozen=True)
class ResNetConfig:
    """Which ResNet, which weights and how its feature maps are pooled.

    ``weights``: ``"shipped"``, ``"imagenet"``, ``"random"`` or a path to a weights file.
    ``input_size``: side the 224x224 crops are resized to; ``None`` takes the size the weights were
    trained at (96 for the shipped backbone, 224 otherwise).
    """

    architecture: str = "resnet10"
    weights: str = "shipped"
    pooling: Pooling = "max"
    input_size: int | None = None
    batch_size: int = 32
    device: str = "auto"
    seed: int = 0
    use_file_standardizer: bool = True


@dataclass
class LoadedWeights:
    """A backbone's tensors and what its file says about them."""

    state_dict: dict[str, torch.Tensor]
    source: str
    sha256: str
    architecture: str | None = None
    input_size: int | None = None
    standardizer: Standardizer | None = None
    standardizer_pooling: str | None = None
    meta: dict[str, Any] = field(default_factory=dict)


def build_resnet(architecture: str, pooling: Pooling, num_classes: int = 0) -> torch.nn.Module:
    """A torchvision ResNet; ``num_classes=0`` removes the classifier (the feature extractor).

    ``resnet10`` is torchvision's ResNet with one BasicBlock per stage: small enough (4.9 M
    parameters, ~10 MB in float16) to train on this project's CPUs and to ship in the repository.
    """
    import torch
    from torchvision.models import get_model
    from torchvision.models.resnet import BasicBlock, ResNet

    if architecture not in ARCHITECTURES:
        raise FeatureError(f"unknown architecture {architecture!r}; choose one of {', '.join(ARCHITECTURES)}")
    model: ResNet
    if architecture == "resnet10":
        model = ResNet(BasicBlock, [1, 1, 1, 1])
    else:
        model = get_model(architecture, weights=None)
    width = model.fc.in_features
    model.fc = torch.nn.Linear(width, num_classes) if num_classes else torch.nn.Identity()
    model.avgpool = torch.nn.AdaptiveMaxPool2d(1) if pooling == "max" else torch.nn.AdaptiveAvgPool2d(1)
    return model


def feature_width(model: torch.nn.Module) -> int:
    """Channels after global pooling (512 for resnet10/18/34, 2048 for resnet50)."""
    last: Any = model.layer4[-1]  # type: ignore[index]
    conv = last.conv3 if hasattr(last, "conv3") else last.conv2
    return int(conv.out_channels)


def load_weights(config: ResNetConfig, model: torch.nn.Module) -> LoadedWeights:
    """Resolve ``config.weights`` to tensors, never downloading anything."""
    if config.weights == "random":
        import torch

        torch.manual_seed(config.seed)
        fresh = build_resnet(config.architecture, config.pooling)
        state = {k: v for k, v in fresh.state_dict().items() if not k.startswith("fc.")}
        return LoadedWeights(state, f"random(seed={config.seed})", _tensors_sha256(state))
    if config.weights == "imagenet":
        return _imagenet_weights(config.architecture)
    path = SHIPPED_WEIGHTS if config.weights == "shipped" else Path(config.weights).expanduser()
    return read_weights_file(path)


def read_weights_file(path: Path) -> LoadedWeights:
    """A plain state dict, or a backbone file from vision/backbone.py (``{"state_dict": ..., ...}``)."""
    import torch

    if not path.is_file():
        raise WeightsUnavailableError(f"weights file {path} does not exist")
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several unrelated types for a corrupt file
        raise FeatureError(f"{path} is not a readable torch weights file: {exc}") from exc
    if not isinstance(blob, dict):
        raise FeatureError(f"{path} holds a {type(blob).__name__}, not a state dict")
    if "state_dict" not in blob:
        return LoadedWeights(_float_state(blob), str(path), sha)
    stats = None
    if "feature_mean" in blob and "feature_std" in blob:
        stats = Standardizer(blob["feature_mean"].float().numpy(), blob["feature_std"].float().numpy())
    return LoadedWeights(
        _float_state(blob["state_dict"]),
        str(path),
        sha,
        architecture=blob.get("architecture"),
        input_size=blob.get("input_size"),
        standardizer=stats,
        standardizer_pooling=blob.get("standardizer_pooling"),
        meta=dict(blob.get("meta", {})),
    )


def _imagenet_weights(architecture: str) -> LoadedWeights:
    import torch
    from torchvision.models import get_model_weights

    if architecture == "resnet10":
        raise WeightsUnavailableError("torchvision has no ImageNet weights for resnet10")
    enum = get_model_weights(architecture).DEFAULT
    cached = Path(torch.hub.get_dir()) / "checkpoints" / Path(enum.url).name
    if not cached.is_file():
        raise WeightsUnavailableError(
            f"ImageNet weights {enum} are not in the torch cache ({cached}); with internet run "
            f"`python -c \"import torchvision; torchvision.models.get_model_weights('{architecture}')"
            f'.DEFAULT.get_state_dict()"` once, or pass --weights PATH'
        )
    state = enum.get_state_dict(progress=False)
    sha = hashlib.sha256(cached.read_bytes()).hexdigest()
    return LoadedWeights(_float_state(state), f"torchvision:{enum}", sha, architecture=architecture)


def _float_state(state: dict[str, Any]) -> dict[str, torch.Tensor]:
    """float32 copies of the tensors, without the classifier (which the extractor removes)."""
    out = {}
    for key, value in state.items():
        if key.startswith("fc."):
            continue
        out[key] = value.float() if value.is_floating_point() else value
    return out


def _tensors_sha256(state: dict[str, torch.Tensor]) -> str:
    h = hashlib.sha256()
    for key in sorted(state):
        h.update(key.encode())
        h.update(state[key].detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


class ResNetExtractor(FeatureExtractor):
    """Both crops through one ResNet without classifier; pooled vectors concatenated (colour, normals)."""

    def __init__(self, config: ResNetConfig | None = None) -> None:
        import torch

        self.config = config or ResNetConfig()
        model = build_resnet(self.config.architecture, self.config.pooling)
        weights = load_weights(self.config, model)
        if weights.architecture and weights.architecture != self.config.architecture:
            raise FeatureError(
                f"{weights.source} holds {weights.architecture} weights, "
                f"configured for {self.config.architecture}"
            )
        missing, unexpected = model.load_state_dict(weights.state_dict, strict=False)
        if missing or unexpected:
            raise FeatureError(
                f"{weights.source} does not fit {self.config.architecture}: "
                f"missing {missing[:3]}, unexpected {unexpected[:3]}"
            )
        self.device = torch.device(
            ("cuda" if torch.cuda.is_available() else "cpu")
            if self.config.device == "auto"
            else self.config.device
        )
        self.model = model.eval().to(self.device)
        self.input_size = self.config.input_size or weights.input_size or 224
        self.weights = weights
        self.weights_sha256 = weights.sha256
        self.dim = 2 * feature_width(model)
        self.name = f"{self.config.architecture}-{self.config.pooling}-{self.input_size}px"
        if (
            self.config.use_file_standardizer
            and weights.standardizer is not None
            and weights.standardizer_pooling in (None, self.config.pooling)
        ):
            if weights.standardizer.mean.shape[0] != self.dim:
                raise FeatureError(f"{weights.source}: its standardiser does not match {self.dim}-d features")
            self.standardizer = weights.standardizer
        self._mean = torch.tensor(IMAGENET_MEAN, device=self.device).view(1, 3, 1, 1)
        self._std = torch.tensor(IMAGENET_STD, device=self.device).view(1, 3, 1, 1)
        logger.info("features: %s", self.describe())

    def describe(self) -> dict[str, Any]:
        return {
            "extractor": "resnet",
            "architecture": self.config.architecture,
            "pooling": self.config.pooling,
            "input_size": self.input_size,
            "weights_source": self.weights.source,
            "weights_sha256": self.weights_sha256,
            "standardized": self.standardizer is not None,
            "dim": self.dim,
            "device": str(self.device),
        }

    def extract_raw(self, views: Sequence[FeatureInput]) -> FloatArray:
        def run(batch: Sequence[FeatureInput]) -> FloatArray:
            images = np.stack([v.color for v in batch] + [v.normals for v in batch])
            pooled = self.model(self._prepare(images)).float().cpu().numpy()
            half = len(batch)
            return np.concatenate([pooled[:half], pooled[half:]], axis=1)

        return extract_in_batches(views, self.config.batch_size, self.dim, run)

    def _prepare(self, images: npt.NDArray[np.uint8]) -> torch.Tensor:
        """uint8 (n, H, W, 3) -> normalised float (n, 3, S, S) on the device."""
        import torch
        from torch.nn.functional import interpolate

        x = torch.from_numpy(images).to(self.device).permute(0, 3, 1, 2).float().div_(255.0)
        if x.shape[-1] != self.input_size or x.shape[-2] != self.input_size:
            x = interpolate(x, size=(self.input_size, self.input_size), mode="bilinear", antialias=True)
        return (x - self._mean) / self._std


@dataclass(frozen=True)
class HandmadeConfig:
    """Joint RGB histogram with ``bins`` per channel over object pixels, plus 3-D extents."""

    bins: int = 4
    extents_weight: float = 1.0


class HandmadeExtractor(FeatureExtractor):
    """The non-learned baseline: normalised colour histogram (object pixels) + sorted 3-D extents (m).

    Views without measured extents get zeros there, so the baseline degrades to colour only.
    """

    def __init__(self, config: HandmadeConfig | None = None) -> None:
        self.config = config or HandmadeConfig()
        if not 2 <= self.config.bins <= 16:
            raise FeatureError(f"histogram bins must be 2..16, got {self.config.bins}")
        self.dim = self.config.bins**3 + 3
        self.name = f"handmade-hist{self.config.bins}"
        self.weights_sha256 = hashlib.sha256(repr(self.config).encode()).hexdigest()

    def describe(self) -> dict[str, Any]:
        return {
            "extractor": "handmade",
            "bins": self.config.bins,
            "weights_source": "none",
            "weights_sha256": self.weights_sha256,
            "standardized": self.standardizer is not None,
            "dim": self.dim,
            "device": "cpu",
        }

    def extract_raw(self, views: Sequence[FeatureInput]) -> FloatArray:
        out = np.zeros((len(views), self.dim), dtype=np.float32)
        b = self.config.bins
        for i, view in enumerate(views):
            pixels = view.color.reshape(-1, 3) if view.mask is None else view.color[view.mask]
            if len(pixels) == 0:
                pixels = view.color.reshape(-1, 3)
            q = (pixels.astype(np.int64) * b) // 256
            hist = np.bincount((q[:, 0] * b + q[:, 1]) * b + q[:, 2], minlength=b**3)
            out[i, : b**3] = hist / hist.sum()
            if view.extents is not None:
                out[i, b**3 :] = self.config.extents_weight * np.asarray(view.extents, dtype=np.float32)
        return out


def collinearity(features: npt.ArrayLike, max_rows: int = 2000) -> dict[str, float]:
    """How much the features point one way, as the learner sees them (L2-normalised, uncentred).

    ``mean_cosine``: mean pairwise cosine similarity (near 1 for random-init ResNets: distances then
    mostly measure brightness); ``effective_dim``: participation ratio ``(Σλ)² / Σλ²`` of the second
    moment's eigenvalues (1 when every vector is the same direction).
    """
    x = np.asarray(features, dtype=np.float64)[:max_rows]
    x = x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
    n = len(x)
    if n < 2:
        return {"mean_cosine": 1.0, "effective_dim": 1.0}
    gram = x @ x.T
    eig = np.clip(np.linalg.eigvalsh(gram), 0.0, None)
    return {
        "mean_cosine": float((gram.sum() - n) / (n * (n - 1))),
        "effective_dim": float(eig.sum() ** 2 / max(float((eig**2).sum()), 1e-12)),
    }


def make_extractor(spec: str = "default", **overrides: Any) -> FeatureExtractor:
    """An extractor by short name, as the CLI's ``--features NAME`` spells it.

    ``default`` (= ``DEFAULT_FEATURES``: ``lite0``, best on real photographs, docs/FEATURES.md),
    ``lite0``, ``shipped``, ``random`` (resnet18 at 224 px unless overridden), ``imagenet`` (resnet50
    as in the paper), ``handmade``, or a path to a weights file. Keyword overrides go to
    :class:`ResNetConfig` (to :class:`vision.efficientnet.TwoStreamConfig` for lite0).
    Weights without a standardiser of their own get the one shipped for them in
    vision/weights/standardizers/, when there is one.
    """
    extractor = _make(DEFAULT_FEATURES if spec == "default" else spec, overrides)
    path = standardizer_path(extractor)
    if extractor.standardizer is None and path.is_file():
        extractor.standardizer = Standardizer.load(path, extractor.identity)
    return extractor


def _make(spec: str, overrides: dict[str, Any]) -> FeatureExtractor:
    if spec == "handmade":
        return HandmadeExtractor()
    if spec in LITE0_NAMES:
        from vision.efficientnet import TwoStreamConfig, TwoStreamExtractor

        allowed = {k: v for k, v in overrides.items() if k in TwoStreamConfig.__dataclass_fields__}
        return TwoStreamExtractor(TwoStreamConfig(**allowed))
    if spec == "shipped":
        return ResNetExtractor(ResNetConfig(**{"weights": "shipped", **overrides}))
    if spec == "random":
        defaults = {"architecture": "resnet18", "weights": "random", "input_size": 224}
        return ResNetExtractor(ResNetConfig(**{**defaults, **overrides}))
    if spec == "imagenet":
        return ResNetExtractor(
            ResNetConfig(**{"architecture": "resnet50", "weights": "imagenet", **overrides})
        )
    if Path(spec).expanduser().is_file():
        return ResNetExtractor(ResNetConfig(**{"weights": spec, **overrides}))
    raise FeatureError(
        f"unknown features {spec!r}: use default, lite0, shipped, random, imagenet, handmade or a path"
    )


def standardizer_path(extractor: FeatureExtractor) -> Path:
    """Where a shipped standardiser for weights that carry none lives (vision/weights/standardizers/)."""
    return SHIPPED_WEIGHTS.parent / "standardizers" / f"{extractor.identity.replace('@', '-')}.npz"


def _describe(obj: object) -> str:
    if isinstance(obj, np.ndarray):
        return f"{obj.dtype} {obj.shape}"
    return type(obj).__name__
