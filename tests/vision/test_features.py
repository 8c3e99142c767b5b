"""Feature extraction on random images: shapes, the two streams, weights sources, the baseline, the cache."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
import torch

from vision.backbone import BackboneError, RenderConfig, TrainConfig, ViewSet, ViewStore, train_backbone
from vision.feature_cache import FeatureCache
from vision.features import (
    SHIPPED_WEIGHTS,
    FeatureError,
    FeatureInput,
    HandmadeExtractor,
    ResNetConfig,
    ResNetExtractor,
    Standardizer,
    WeightsUnavailableError,
    build_resnet,
    collinearity,
    make_extractor,
)

SMALL = {"architecture": "resnet10", "weights": "random", "input_size": 32, "device": "cpu"}


def views(n: int, seed: int = 0, size: int = 64) -> list[FeatureInput]:
    rng = np.random.default_rng(seed)
    return [
        FeatureInput(
            color=rng.integers(0, 256, (size, size, 3), dtype=np.uint8),
            normals=rng.integers(0, 256, (size, size, 3), dtype=np.uint8),
        )
        for _ in range(n)
    ]


@pytest.fixture(scope="module")
def small() -> ResNetExtractor:
    return ResNetExtractor(ResNetConfig(**SMALL))  # type: ignore[arg-type]


def test_two_streams_concatenated(small: ResNetExtractor) -> None:
    v = views(3)
    feats = small(v)
    assert feats.shape == (3, 1024) and feats.dtype == np.float32 and small.dim == 1024
    # changing only the normals crop changes only the second half
    changed = [FeatureInput(color=x.color, normals=255 - x.normals) for x in v]
    other = small(changed)
    np.testing.assert_allclose(other[:, :512], feats[:, :512], rtol=1e-5, atol=1e-5)
    assert not np.allclose(other[:, 512:], feats[:, 512:])


def test_batching_does_not_change_features() -> None:
    v = views(5)
    a = ResNetExtractor(ResNetConfig(**{**SMALL, "batch_size": 2}))(v)  # type: ignore[arg-type]
    b = ResNetExtractor(ResNetConfig(**{**SMALL, "batch_size": 8}))(v)  # type: ignore[arg-type]
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-4)
    assert ResNetExtractor(ResNetConfig(**SMALL))([]).shape == (0, 1024)  # type: ignore[arg-type]


def test_random_init_is_seeded_and_identified(small: ResNetExtractor) -> None:
    again = ResNetExtractor(ResNetConfig(**SMALL))  # type: ignore[arg-type]
    other = ResNetExtractor(ResNetConfig(**{**SMALL, "seed": 1}))  # type: ignore[arg-type]
    assert again.weights_sha256 == small.weights_sha256 != other.weights_sha256
    np.testing.assert_allclose(again(views(2)), small(views(2)))
    info = small.describe()
    assert info["architecture"] == "resnet10" and info["device"] == "cpu"
    assert info["weights_source"] == "random(seed=0)" and len(info["weights_sha256"]) == 64


def test_pooling_is_configurable() -> None:
    v = views(2)
    # 64 px leaves a 2x2 map after layer4 (32 px would leave 1x1, where both poolings agree)
    mx = ResNetExtractor(ResNetConfig(**{**SMALL, "pooling": "max", "input_size": 64}))(v)  # type: ignore[arg-type]
    av = ResNetExtractor(ResNetConfig(**{**SMALL, "pooling": "avg", "input_size": 64}))(v)  # type: ignore[arg-type]
    assert (mx >= av - 1e-5).all() and not np.allclose(mx, av)


def test_weights_file_round_trip(tmp_path: Path, small: ResNetExtractor) -> None:
    path = tmp_path / "w.pt"
    torch.save(small.model.state_dict(), path)
    loaded = ResNetExtractor(ResNetConfig(**{**SMALL, "weights": str(path)}))  # type: ignore[arg-type]
    assert loaded.weights_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    np.testing.assert_allclose(loaded(views(2)), small(views(2)), rtol=1e-5, atol=1e-5)


def test_bad_weights_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(WeightsUnavailableError, match="does not exist"):
        ResNetExtractor(ResNetConfig(**{**SMALL, "weights": str(tmp_path / "none.pt")}))  # type: ignore[arg-type]
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a torch file")
    with pytest.raises(FeatureError, match="not a readable"):
        ResNetExtractor(ResNetConfig(**{**SMALL, "weights": str(corrupt)}))  # type: ignore[arg-type]
    wrong = tmp_path / "r18.pt"
    torch.save(build_resnet("resnet18", "max").state_dict(), wrong)
    with pytest.raises(FeatureError, match="does not fit"):
        ResNetExtractor(ResNetConfig(**{**SMALL, "weights": str(wrong)}))  # type: ignore[arg-type]
    with pytest.raises(FeatureError, match="unknown architecture"):
        ResNetExtractor(ResNetConfig(**{**SMALL, "architecture": "vgg"}))  # type: ignore[arg-type]


def test_imagenet_weights_are_never_downloaded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path))
    with pytest.raises(WeightsUnavailableError, match="not in the torch cache"):
        make_extractor("imagenet", input_size=32, device="cpu")


def test_bad_views_are_clear_errors() -> None:
    with pytest.raises(FeatureError, match="uint8"):
        FeatureInput(color=np.zeros((32, 32, 3), dtype=np.float32), normals=np.zeros((32, 32, 3), np.uint8))
    with pytest.raises(FeatureError, match="mask"):
        FeatureInput(
            np.zeros((32, 32, 3), np.uint8), np.zeros((32, 32, 3), np.uint8), mask=np.ones((8, 8), bool)
        )
    with pytest.raises(FeatureError, match="unknown features"):
        make_extractor("no-such-thing")


def test_handmade_baseline_histograms_object_pixels() -> None:
    color = np.zeros((32, 32, 3), np.uint8)
    color[:16] = (255, 0, 0)  # red object on the top half, black background
    mask = np.zeros((32, 32), bool)
    mask[:16] = True
    extents = np.array([0.3, 0.2, 0.1], np.float32)
    ex = HandmadeExtractor()
    f = ex([FeatureInput(color, np.zeros_like(color), mask=mask, extents=extents)])
    assert f.shape == (1, ex.dim) == (1, 4**3 + 3)
    hist = f[0, :64]
    assert hist.sum() == pytest.approx(1.0) and hist.max() == pytest.approx(1.0)  # only red counted
    np.testing.assert_allclose(f[0, 64:], extents)
    unmasked = ex([FeatureInput(color, np.zeros_like(color))])[0, :64]
    assert unmasked.max() == pytest.approx(0.5)


def test_standardizer_centres_collinear_features() -> None:
    rng = np.random.default_rng(0)
    common = rng.random(64) + 5.0
    x = (common + 0.01 * rng.normal(size=(200, 64))).astype(np.float32)

    def cos(a: np.ndarray) -> float:
        unit = a / np.linalg.norm(a, axis=1, keepdims=True)
        return float(np.mean(unit @ unit.T))

    assert cos(x) > 0.99
    z = Standardizer.fit(x)(x)
    np.testing.assert_allclose(z.mean(axis=0), 0.0, atol=1e-4)
    assert abs(cos(z)) < 0.05
    with pytest.raises(FeatureError):
        Standardizer.fit(x[:1])


def test_cache_returns_the_same_features_without_recomputing(tmp_path: Path, small: ResNetExtractor) -> None:
    cache = FeatureCache(tmp_path)
    v = views(4)
    first = cache(small, v)
    assert (cache.stats.hits, cache.stats.misses) == (0, 4)
    again = cache(small, v[:2] + views(1, seed=9))
    assert (cache.stats.hits, cache.stats.misses) == (2, 5)
    np.testing.assert_allclose(again[:2], first[:2])
    np.testing.assert_allclose(again[2:], small(views(1, seed=9)), rtol=1e-5, atol=1e-5)
    files = sorted(tmp_path.rglob("*.npy"))
    assert len(files) == 5 and not list(tmp_path.rglob("*.tmp"))
    assert np.load(files[0], allow_pickle=False).shape == (1024,)
    # a torn or foreign entry is recomputed, never trusted
    files[0].write_bytes(b"garbage")
    other = FeatureCache(tmp_path)
    other(small, v + views(1, seed=9))
    assert other.stats.misses == 1


def test_cache_keys_on_backbone_and_weights(tmp_path: Path, small: ResNetExtractor) -> None:
    cache = FeatureCache(tmp_path)
    v = views(2)
    cache(small, v)
    other = ResNetExtractor(ResNetConfig(**{**SMALL, "seed": 3}))  # type: ignore[arg-type]
    cache(other, v)
    cache(HandmadeExtractor(), v)
    assert cache.stats.hits == 0 and len({p.parent.parent for p in tmp_path.rglob("*.npy")}) == 3


@pytest.mark.skipif(not SHIPPED_WEIGHTS.is_file(), reason=f"shipped backbone {SHIPPED_WEIGHTS} not built yet")
def test_shipped_backbone_loads_and_states_itself() -> None:
    ex = make_extractor("shipped", device="cpu")
    info = ex.describe()
    assert info["weights_sha256"] == hashlib.sha256(SHIPPED_WEIGHTS.read_bytes()).hexdigest()
    assert SHIPPED_WEIGHTS.stat().st_size <= 20 * 2**20
    f = ex(views(2, size=224))
    assert f.shape == (2, ex.dim) and np.isfinite(f).all()


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> tuple[ViewStore, ViewSet]:
    store = ViewStore(tmp_path_factory.mktemp("views"), RenderConfig(width=160, height=120, n_frames=3))
    return store, store.collect(["banana", "mug"], lambda c: [1], [1, 2], variants=2)


def test_view_store_renders_once_and_keeps_npz(rendered: tuple[ViewStore, ViewSet]) -> None:
    store, views = rendered
    assert len(views.views) == 2 * 2 * 2 * 3 and set(views.labels) == {"banana", "mug"}
    v = views.views[0]
    assert v.color.shape == v.normals.shape == (224, 224, 3) and v.mask is not None and v.mask.any()
    assert (
        v.extents is not None and 0.05 < v.extents[0] < 0.4 and v.extents[0] >= v.extents[1] >= v.extents[2]
    )
    files = sorted(store.root.glob("*.npz"))
    assert len(files) == 2 * 2 * 2
    with np.load(files[0], allow_pickle=False) as data:
        assert data["color"].dtype == np.uint8
    again = store.showing("banana", 1, 1, variants=2)
    np.testing.assert_array_equal(again[0][0].color, views.views[0].color)
    # variant 1 is the same frames with extra depth noise: same colour, different normals
    np.testing.assert_array_equal(again[1][0].color, again[0][0].color)
    assert not np.array_equal(again[1][0].normals, again[0][0].normals)


def test_backbone_trains_and_is_loadable(rendered: tuple[ViewStore, ViewSet], tmp_path: Path) -> None:
    _, views = rendered
    config = TrainConfig(input_size=32, epochs=2, batch_size=8)
    out = tmp_path / "backbone.pt"
    report = train_backbone(config, out, views=views, log=lambda _: None)
    assert report.categories == ["banana", "mug"] and report.images == 2 * len(views.views)
    assert report.sha256 == hashlib.sha256(out.read_bytes()).hexdigest() and report.bytes < 20 * 2**20
    ex = make_extractor(str(out), device="cpu")
    assert ex.describe()["input_size"] == 32 and ex.standardizer is not None
    feats = ex(views.views)
    assert np.isfinite(feats).all() and abs(float(feats.mean())) < 0.5  # standardised on these very views
    # reproducible: the same seed gives the same weights
    again = train_backbone(config, tmp_path / "again.pt", views=views, log=lambda _: None)
    np.testing.assert_allclose(
        make_extractor(again.output, device="cpu")(views.views[:2]), feats[:2], atol=1e-3
    )


def test_backbone_refuses_too_little_data(tmp_path: Path) -> None:
    with pytest.raises(BackboneError, match="too little"):
        train_backbone(
            TrainConfig(input_size=32, epochs=1), tmp_path / "x.pt", views=ViewSet(), log=lambda _: None
        )


def test_collinearity_measures_how_much_features_point_one_way() -> None:
    rng = np.random.default_rng(0)
    same = np.ones((50, 16)) + 0.001 * rng.normal(size=(50, 16))
    spread = rng.normal(size=(50, 16))
    a, b = collinearity(same), collinearity(spread)
    assert a["mean_cosine"] > 0.99 and a["effective_dim"] < 1.01
    assert abs(b["mean_cosine"]) < 0.1 and b["effective_dim"] > 8


def test_shipped_standardizer_is_attached_and_checked(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import vision.features as features

    monkeypatch.setattr(features, "SHIPPED_WEIGHTS", tmp_path / "weights" / "none.pt")
    plain = make_extractor("random", **{k: v for k, v in SMALL.items() if k != "weights"})
    assert plain.standardizer is None
    stats = Standardizer.fit(plain.extract_raw(views(4)))
    stats.save(features.standardizer_path(plain), plain.identity)
    again = make_extractor("random", **{k: v for k, v in SMALL.items() if k != "weights"})
    assert again.standardizer is not None and again.standardizer.digest() == stats.digest()
    np.testing.assert_allclose(again(views(4)).mean(axis=0), 0.0, atol=1e-3)
    with pytest.raises(FeatureError, match="standardises"):
        Standardizer.load(features.standardizer_path(plain), "someone-else@0")


# ---------------------------------------------------------------- ImageNet EfficientNet-Lite0 colour stream

PCL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "pcl"
_LITE0_STRIDES = (1, 2, 2, 2, 1, 2, 1)
_LITE0_REPEATS = (1, 2, 2, 3, 3, 4, 1)


def _same_pad(x: torch.Tensor, kernel: int, stride: int) -> torch.Tensor:
    """TensorFlow "same" padding, as the weights' reference implementation pads."""
    pads = []
    for size in (x.shape[-1], x.shape[-2]):
        total = max((-(-size // stride) - 1) * stride + kernel - size, 0)
        pads += [total // 2, total - total // 2]
    return torch.nn.functional.pad(x, pads)


def _reference_lite0(state: dict[str, torch.Tensor], x: torch.Tensor) -> torch.Tensor:
    """EfficientNet-Lite0 logits written straight from the reference keys (no timm involved)."""
    from torch.nn import functional as tnf

    def bn(t: torch.Tensor, p: str) -> torch.Tensor:
        mean, var = state[f"{p}.running_mean"], state[f"{p}.running_var"]
        return tnf.batch_norm(t, mean, var, state[f"{p}.weight"], state[f"{p}.bias"], eps=1e-3)

    def conv(t: torch.Tensor, key: str, stride: int = 1, groups: int = 1) -> torch.Tensor:
        w = state[key]
        return tnf.conv2d(_same_pad(t, w.shape[-1], stride), w, stride=stride, groups=groups)

    x = tnf.relu6(bn(conv(x, "_conv_stem.weight", 2), "_bn0"))
    strides = [
        s if j == 0 else 1 for s, n in zip(_LITE0_STRIDES, _LITE0_REPEATS, strict=True) for j in range(n)
    ]
    for i, stride in enumerate(strides):
        p, inp = f"_blocks.{i}", x
        if f"{p}._expand_conv.weight" in state:
            x = tnf.relu6(bn(conv(x, f"{p}._expand_conv.weight"), f"{p}._bn0"))
        x = tnf.relu6(bn(conv(x, f"{p}._depthwise_conv.weight", stride, groups=x.shape[1]), f"{p}._bn1"))
        x = bn(conv(x, f"{p}._project_conv.weight"), f"{p}._bn2")
        if stride == 1 and x.shape == inp.shape:
            x = x + inp
    x = tnf.relu6(bn(conv(x, "_conv_head.weight"), "_bn1")).mean(dim=(2, 3))
    return tnf.linear(x, state["_fc.weight"], state["_fc.bias"])


def _lite0_or_skip() -> Path:
    from vision.efficientnet import lite0_weights_path

    try:
        return lite0_weights_path()
    except WeightsUnavailableError as exc:
        pytest.skip(f"EfficientNet-Lite0 weights not installed: {exc}")


def test_lite0_key_mapping_gives_the_reference_logits() -> None:
    from vision.efficientnet import build_lite0, load_lite0, map_lite_keys

    reference = torch.load(_lite0_or_skip(), map_location="cpu", weights_only=True)
    mapped = map_lite_keys(reference, build_lite0(1000))
    assert len(mapped) == len(reference)  # one-to-one
    model, _ = load_lite0()
    x = torch.randn(2, 3, 224, 224, generator=torch.Generator().manual_seed(0))
    with torch.inference_mode():
        np.testing.assert_allclose(
            model(x).numpy(), _reference_lite0(reference, x).numpy(), atol=2e-3, rtol=1e-3
        )
    broken = {("_blocks.99.x.weight" if k == "_conv_stem.weight" else k): v for k, v in reference.items()}
    with pytest.raises(FeatureError, match="no counterpart"):
        map_lite_keys(broken, build_lite0(1000))
    with pytest.raises(FeatureError, match="missing"):
        map_lite_keys({k: v for k, v in reference.items() if k != "_fc.bias"}, build_lite0(1000))


def test_lite0_calls_the_real_mug_a_coffee_mug() -> None:
    """The ImageNet class of the mug in the real PCL capture, inputs normalised with mean/std 0.5."""
    from PIL import Image
    from torchvision.models import ResNet50_Weights

    from vision.efficientnet import load_lite0
    from vision.preprocess import crop, square_box
    from vision.sources.pcd import read_pcd

    path = PCL / "table_scene_mug_stereo_textured.pcd"
    if not path.exists():
        pytest.skip(f"real PCD capture not found: {path} (../shared/data/pcl relative to the repo)")
    _lite0_or_skip()
    frame = read_pcd(path)
    # the mug, handle included, as a person reads its box off the image (not the segmenter's, which
    # other work changes); the square crop around it with a 5 % margin
    box = np.zeros(frame.color.shape[:2], bool)
    box[233:386, 330:496] = True
    square = crop(frame.color, square_box(box, 0.05), (124, 116, 104))
    image = np.asarray(Image.fromarray(square).resize((224, 224), Image.Resampling.BILINEAR)).copy()
    x = (torch.from_numpy(image).permute(2, 0, 1)[None].float() / 255.0 - 0.5) / 0.5
    model, _ = load_lite0()
    with torch.inference_mode():
        top = int(model(x).argmax())
    assert ResNet50_Weights.IMAGENET1K_V1.meta["categories"][top] == "coffee mug"


def test_two_stream_extractor_streams_weights_and_identity() -> None:
    from vision.efficientnet import LITE0_WIDTH, TwoStreamConfig, TwoStreamExtractor, weigh_streams

    _lite0_or_skip()
    ex = make_extractor("lite0", device="cpu", batch_size=2)
    assert isinstance(ex, TwoStreamExtractor) and ex.dim == LITE0_WIDTH + 512
    v = views(3, size=224)
    raw = ex.extract_raw(v)
    assert raw.shape == (3, ex.dim) and np.isfinite(raw).all()
    # changing the normals crop leaves the colour stream alone
    other = ex.extract_raw([FeatureInput(x.color, 255 - x.normals) for x in v])
    np.testing.assert_allclose(other[:, :LITE0_WIDTH], raw[:, :LITE0_WIDTH], rtol=1e-4, atol=1e-4)
    out = ex(v)
    w = ex.config.color_weight
    np.testing.assert_allclose(np.linalg.norm(out[:, :LITE0_WIDTH], axis=1), w, rtol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(out[:, LITE0_WIDTH:], axis=1), 1 - w, rtol=1e-5)
    colour_only = weigh_streams(raw, LITE0_WIDTH, 1.0)
    assert not colour_only[:, LITE0_WIDTH:].any()
    # the stream weight is part of the identity a memory records, the cache key is not
    heavier = TwoStreamExtractor(TwoStreamConfig(color_weight=0.9, device="cpu"))
    assert heavier.identity != ex.identity and heavier.name == ex.name
    with pytest.raises(FeatureError, match="color_weight"):
        TwoStreamConfig(color_weight=1.5)


def test_a_view_without_depth_has_no_normals_stream() -> None:
    """A photograph's flat normals crop is a stand-in, not a measurement: lite0 gives it the colour
    stream alone, at the norm of a two-stream feature; RGB-D views beside it are as before."""
    from vision.efficientnet import LITE0_WIDTH

    _lite0_or_skip()
    ex = make_extractor("lite0", device="cpu", batch_size=4)
    rgbd = views(3, size=224)
    photos = [FeatureInput(v.color, v.normals, depth_measured=False) for v in rgbd]
    other_crop = [FeatureInput(v.color, 255 - v.normals, depth_measured=False) for v in rgbd]
    raw = ex.extract_raw(photos)
    assert np.isnan(raw[:, LITE0_WIDTH:]).all() and np.isfinite(raw[:, :LITE0_WIDTH]).all()
    out = ex(photos)
    np.testing.assert_array_equal(out, ex(other_crop))  # the stand-in crop is never read
    assert not out[:, LITE0_WIDTH:].any()
    w = ex.config.color_weight
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), np.hypot(w, 1 - w), rtol=1e-5)
    colour = raw[:, :LITE0_WIDTH] / np.linalg.norm(raw[:, :LITE0_WIDTH], axis=1, keepdims=True)
    np.testing.assert_allclose(out[:, :LITE0_WIDTH] / np.hypot(w, 1 - w), colour, rtol=1e-4, atol=1e-6)
    alone = ex(rgbd)
    mixed = ex([rgbd[0], photos[1], rgbd[2]])
    np.testing.assert_allclose(mixed[[0, 2]], alone[[0, 2]], rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(mixed[1], out[1], rtol=1e-4, atol=1e-5)
    assert np.linalg.norm(alone[:, LITE0_WIDTH:], axis=1).min() > 0.29  # RGB-D keeps its normals


def test_weigh_streams_gives_a_missing_normals_stream_no_weight() -> None:
    from vision.efficientnet import weigh_streams

    rng = np.random.default_rng(3)
    x = rng.normal(size=(4, 10)).astype(np.float32)
    x[1, 6:] = np.nan
    out = weigh_streams(x, 6, 0.7)
    c, n = x[:, :6], x[:, 6:]
    expected = np.concatenate(
        [
            0.7 * c / np.linalg.norm(c, axis=1, keepdims=True),
            0.3 * n / np.linalg.norm(n, axis=1, keepdims=True),
        ],
        axis=1,
    )
    np.testing.assert_allclose(out[[0, 2, 3]], expected[[0, 2, 3]], rtol=1e-6)
    np.testing.assert_allclose(out[1, :6], np.hypot(0.7, 0.3) * c[1] / np.linalg.norm(c[1]), rtol=1e-6)
    assert np.isfinite(out).all() and not out[1, 6:].any()
    with pytest.raises(FeatureError, match="without depth"):
        Standardizer.fit(x)


def test_digest_marks_only_views_without_depth() -> None:
    rng = np.random.default_rng(7)
    view = FeatureInput(
        rng.integers(0, 256, (16, 16, 3), dtype=np.uint8), rng.integers(0, 256, (16, 16, 3), dtype=np.uint8)
    )
    # the key every RGB-D view had before views without depth were told apart: its cache stays valid
    assert view.digest() == "93eeb8e1e45edfdabe935f3da1def249b2329d5d3c85d46bac2edcf5604cb99f"
    photo = FeatureInput(view.color, view.normals, depth_measured=False)
    assert photo.digest() != view.digest()
    assert FeatureInput.from_view(view).depth_measured and not FeatureInput.from_view(photo).depth_measured


def test_background_extraction_gives_the_batch_features(small: ResNetExtractor) -> None:
    from concurrent.futures import ThreadPoolExecutor

    from vision.streaming import BackgroundExtraction

    v = views(7)
    with ThreadPoolExecutor(1) as pool:
        streaming = BackgroundExtraction(small, pool, batch=3)
        for view in v:
            streaming.add(view)
        np.testing.assert_allclose(streaming.features(6), small(v)[:6], rtol=1e-4, atol=1e-4)
        assert streaming.features(7).shape == (7, small.dim)
        with pytest.raises(ValueError, match="only 7"):
            streaming.features(8)
