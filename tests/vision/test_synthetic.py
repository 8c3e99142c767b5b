"""The synthetic corpus: definitions, determinism, ground truth and the documented sensor model."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from vision.frame import RGBDFrame
from vision.synthetic import (
    CatalogError,
    SensorConfig,
    ShowingConfig,
    list_categories,
    load_catalog,
    render_showing,
    session_ids,
)
from vision.synthetic.corpus import CorpusPlan, generate
from vision.synthetic.preview import contact_sheet
from vision.synthetic.sensor import SurfaceInfo, noisy_color, noisy_depth

ROOT = Path(__file__).resolve().parents[2]
REQUIRED = ["mug", "bowl", "banana", "apple", "shampoo", "laundry_detergent", "soda_can", "box_of_cookies"]
IDEAL = ShowingConfig(sensor=SensorConfig.ideal())


@pytest.fixture(scope="module")
def mug_pair() -> tuple[list[RGBDFrame], list[RGBDFrame]]:
    """The same short showing with and without sensor effects (the geometry is identical)."""
    noisy = render_showing("mug", 2, 1, n_frames=8, seed=3)
    ideal = render_showing("mug", 2, 1, n_frames=8, seed=3, config=IDEAL)
    return noisy, ideal


def test_catalogue_has_the_papers_size_and_required_categories() -> None:
    catalog = load_catalog()
    main, base = list_categories(), list_categories(base=True)
    assert len(main) >= 26 and len(base) >= 20
    assert not set(main) & set(base)
    assert set(REQUIRED) <= set(main)
    counts = [len(catalog.category(c).instances) for c in main]
    assert sum(counts) >= 63 and min(counts) >= 2 and max(counts) <= 4
    assert session_ids(catalog) == [1, 2, 3, 4]


def test_colours_are_shared_across_categories() -> None:
    """No main category owns a colour: each instance's main colour also appears in another category."""
    catalog = load_catalog()
    users: dict[tuple[float, ...], set[str]] = defaultdict(set)
    for c in list_categories():
        for inst in catalog.category(c).instances:
            for part in inst.parts:
                users[part.color].add(c)
    for c in list_categories():
        for inst in catalog.category(c).instances:
            assert len(users[inst.parts[0].color]) >= 2, f"{c}/{inst.id} has a colour no other category uses"


def test_instances_of_a_category_differ() -> None:
    catalog = load_catalog()
    for c in list_categories():
        insts = catalog.category(c).instances
        looks = {
            (inst.scale, tuple(p.color for p in inst.parts), json.dumps([p.texture for p in inst.parts]))
            for inst in insts
        }
        assert len(looks) == len(insts), f"{c} has identical instances"


def test_adding_a_category_is_adding_yaml(tmp_path: Path) -> None:
    root = tmp_path / "scenes"
    shutil.copytree(load_catalog().root, root)
    (root / "main" / "rubber_ball.yaml").write_text(
        "id: rubber_ball\nparts:\n  ball: {shape: sphere, radius: 0.03, color: red, material: plastic}\n"
        "instances:\n  - {}\n  - {scale: 1.5}\n"
    )
    assert "rubber_ball" in list_categories(base_dir=root)
    frame = render_showing("rubber_ball", 2, 3, n_frames=1, base_dir=root)[0]
    assert np.asarray(frame.metadata["mask"]).sum() > 200


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("id: broken\nparts: {}\ninstances: [{}]\n", "parts"),
        ("id: broken\nparts:\n  a: {shape: blob, color: red}\ninstances: [{}]\n", "unknown shape"),
        (
            "id: broken\nparts:\n  a: {shape: sphere, radius: 0.1, color: nocolour}\ninstances: [{}]\n",
            "unknown colour",
        ),
        ("id: broken\nparts: [unclosed\n", "not valid YAML"),
        (
            "id: broken\nparts:\n  a: {shape: sphere, radius: 1, texture: {pattern: plaid}}\n"
            "instances: [{}]\n",
            "plaid",
        ),
        ("id: other\nparts:\n  a: {shape: sphere, radius: 0.1}\ninstances: [{}]\n", "file name"),
    ],
)
def test_bad_definitions_name_the_file_and_problem(tmp_path: Path, text: str, problem: str) -> None:
    root = tmp_path / "scenes"
    shutil.copytree(load_catalog().root, root)
    (root / "main" / "broken.yaml").write_text(text)
    with pytest.raises(CatalogError, match=problem) as err:
        load_catalog(root).category("broken").instances[0].meshes()
    assert "broken.yaml" in str(err.value)


def test_showings_are_deterministic_and_carry_ground_truth(
    mug_pair: tuple[list[RGBDFrame], list[RGBDFrame]],
) -> None:
    noisy, _ = mug_pair
    again = render_showing("mug", 2, 1, n_frames=8, seed=3)
    assert len(noisy) == 8
    for a, b in zip(noisy, again, strict=True):
        np.testing.assert_array_equal(a.color, b.color)
        np.testing.assert_array_equal(a.depth, b.depth)
    other = render_showing("mug", 2, 1, n_frames=1, seed=4)[0]
    assert not np.array_equal(other.color, noisy[0].color)
    meta = noisy[0].metadata
    assert (meta["category"], meta["instance"], meta["session"]) == ("mug", 2, 1)
    mask = meta["mask"]
    assert isinstance(mask, np.ndarray) and mask.shape == (480, 640) and mask.dtype == bool
    assert np.asarray(meta["pose"]).shape == (4, 4)
    hands = [bool(f.metadata["hand"]) for f in noisy]
    assert any(hands) and not all(hands)
    assert all(np.asarray(f.metadata["hand_mask"]).any() == h for f, h in zip(noisy, hands, strict=True))


def test_object_is_seen_from_a_robot_head_at_tabletop_range(
    mug_pair: tuple[list[RGBDFrame], list[RGBDFrame]],
) -> None:
    _, ideal = mug_pair
    for frame in ideal:
        mask = frame.metadata["mask"]
        assert isinstance(mask, np.ndarray) and mask.sum() > 300
        z = frame.depth[mask]
        assert 0.6 < float(np.median(z)) < 1.2
        pose = np.asarray(frame.metadata["pose"])
        # the camera looks down: the table normal (object z axis at rest) points up in the image (-y)
        assert pose[1, 2] < -0.3


def _object_frame_points(frame: RGBDFrame, pixels: np.ndarray) -> np.ndarray:
    pts = frame.points()[pixels]
    pose = np.asarray(frame.metadata["pose"])
    return (pts - pose[:3, 3]) @ pose[:3, :3]


def test_masks_match_the_object_geometry(mug_pair: tuple[list[RGBDFrame], list[RGBDFrame]]) -> None:
    """Mask pixels back-project onto the object; other pixels (but the hand's) are never inside it."""
    noisy, ideal = mug_pair
    lo, hi = load_catalog().category("mug").instance(2).extent()
    for clean, real in zip(ideal, noisy, strict=True):
        mask = clean.metadata["mask"]
        hand = clean.metadata["hand_mask"]
        assert isinstance(mask, np.ndarray) and isinstance(hand, np.ndarray)
        np.testing.assert_array_equal(mask, real.metadata["mask"])
        on = _object_frame_points(clean, mask & np.isfinite(clean.depth))
        inside = np.all((on >= lo - 0.002) & (on <= hi + 0.002), axis=1)
        assert inside.mean() > 0.995
        off = _object_frame_points(clean, ~mask & ~hand & np.isfinite(clean.depth))
        within = np.all((off > lo + 0.005) & (off < hi - 0.005), axis=1)
        assert within.sum() == 0
        assert not (mask & hand).any()


def test_depth_noise_follows_the_documented_model(mug_pair: tuple[list[RGBDFrame], list[RGBDFrame]]) -> None:
    noisy, ideal = mug_pair
    cfg = SensorConfig()
    true = np.stack([f.depth for f in ideal]).astype(np.float64)
    seen = np.stack([f.depth for f in noisy]).astype(np.float64)
    both = np.isfinite(true) & np.isfinite(seen)
    mm = seen[both] * 1000.0
    np.testing.assert_allclose(mm, np.round(mm), atol=1e-3)  # whole millimetres
    residual, z = (seen - true)[both], true[both]
    for z0 in np.quantile(z, [0.1, 0.5, 0.9]):
        sel = np.abs(z - z0) < 0.03
        assert sel.sum() > 2000
        expected = np.sqrt(cfg.sigma(z0) ** 2 + cfg.quantum**2 / 12)
        assert abs(residual[sel].std() / expected - 1.0) < 0.15, z0
        assert abs(residual[sel].mean()) < 0.0005
    lost = ~np.isfinite(seen) & np.isfinite(true)
    assert 0.002 < lost.mean() < 0.2


def test_missing_depth_appears_at_object_edges(mug_pair: tuple[list[RGBDFrame], list[RGBDFrame]]) -> None:
    noisy, _ = mug_pair
    from scipy.ndimage import binary_dilation

    frame = noisy[0]
    mask = frame.metadata["mask"]
    assert isinstance(mask, np.ndarray)
    ring = binary_dilation(mask, iterations=6) & ~mask
    far = ~binary_dilation(mask, iterations=40)
    ring_lost = np.isnan(frame.depth[ring]).mean()
    assert ring_lost > 3 * np.isnan(frame.depth[far & (frame.depth > 0.5)]).mean()


def test_dark_and_transparent_objects_lose_depth() -> None:
    still = ShowingConfig(with_hand=False)
    lost = {}
    for category, instance in (("remote_control", 1), ("glass", 1), ("mug", 2)):
        frame = render_showing(category, instance, 2, n_frames=1, config=still)[0]
        mask = np.asarray(frame.metadata["mask"])
        lost[category] = float(np.isnan(frame.depth[mask]).mean())
    assert lost["remote_control"] > 0.3 and lost["glass"] > 0.3  # black plastic, glass
    assert lost["mug"] < 0.1  # white ceramic under soft light


def test_sensor_model_on_a_flat_wall() -> None:
    cfg = SensorConfig(speckle=0.0)
    rng = np.random.default_rng(0)
    shape = (200, 300)
    for z in (0.8, 1.6):
        info = SurfaceInfo(
            depth=np.full(shape, z, np.float32),
            cos_incidence=np.ones(shape, np.float32),
            luminance=np.full(shape, 0.5, np.float32),
            dropout=np.zeros(shape, np.float32),
        )
        d = noisy_depth(info, 525.0, cfg, rng)
        assert np.isfinite(d).all()
        expected = np.sqrt(cfg.sigma(z) ** 2 + cfg.quantum**2 / 12)
        assert abs(np.std(d - z) / expected - 1) < 0.05
    dark = SurfaceInfo(info.depth, info.cos_incidence, np.full(shape, 0.01, np.float32), info.dropout)
    lost = np.isnan(noisy_depth(dark, 525.0, cfg, rng)).mean()
    assert abs(lost - cfg.dark_dropout) < 0.02
    grey = np.full((100, 100, 3), 0.2)
    no_jitter = SensorConfig(exposure_jitter=0.0)
    out = noisy_color(grey, no_jitter, rng).astype(np.float64)
    level = 255 * 0.2 ** (1 / 2.2)
    assert abs(out.mean() - level) < 0.5
    assert abs(out.std() - np.sqrt(no_jitter.color_sigma**2 + no_jitter.shot_noise**2 * level)) < 0.3


def test_empty_table_and_every_session_render() -> None:
    looks = []
    for session in (1, 2, 3, 4):
        frame = render_showing("empty", session=session, n_frames=1)[0]
        assert not np.asarray(frame.metadata["mask"]).any()
        looks.append(frame.color.reshape(-1, 3).mean(axis=0))
    assert min(np.abs(a - b).sum() for i, a in enumerate(looks) for b in looks[i + 1 :]) > 5


def test_unknown_category_instance_or_session_is_a_clear_error() -> None:
    with pytest.raises(CatalogError, match="unknown category"):
        render_showing("spaceship")
    with pytest.raises(CatalogError, match="no instance 9"):
        render_showing("mug", 9)
    with pytest.raises(CatalogError, match="no session 7"):
        render_showing("mug", 1, 7)


def test_corpus_generation_is_cached(tmp_path: Path) -> None:
    plan = CorpusPlan(categories=("apple",), sessions=(2,), n_frames=2)
    first = generate(tmp_path, plan)
    assert first == {"showings_made": 3, "showings_reused": 0, "frames_written": 6}
    folder = tmp_path / "apple" / "1" / "2"
    assert {p.name for p in folder.iterdir()} >= {
        "000_color.png",
        "000_depth.png",
        "000_mask.png",
        "showing.json",
    }
    assert generate(tmp_path, plan)["showings_reused"] == 3


@pytest.mark.slow
def test_corpus_cli_lists_and_refuses_unknown_categories() -> None:
    """The ``apprentice corpus`` verb (run as a process: tests of vision never import the bridge)."""
    run = [sys.executable, "-m", "bridge.cli", "corpus"]
    listed = subprocess.run([*run, "list", "--json"], capture_output=True, text=True, check=True, cwd=ROOT)
    doc = json.loads(listed.stdout)
    assert len(doc["categories"]) >= 26 and len(doc["base_categories"]) >= 20
    assert {"id": "mug", "instances": [1, 2, 3], "sessions": [1, 2, 3, 4]} in doc["categories"]
    bad = subprocess.run([*run, "show", "spaceship"], capture_output=True, text=True, cwd=ROOT)
    assert bad.returncode == 2 and "unknown category" in bad.stderr


def test_contact_sheet_shows_colour_depth_masks_and_truth(
    mug_pair: tuple[list[RGBDFrame], list[RGBDFrame]],
) -> None:
    noisy, _ = mug_pair
    held = next(f for f in noisy if f.metadata["hand"])
    sheet = contact_sheet([noisy[0], held])
    assert sheet.shape == (2 * 240, 4 * 320, 3)
    colour, depth, masks = sheet[:240, :320], sheet[:240, 320:640], sheet[240:, 640:960]
    assert colour.std() > 10 and depth.std() > 10
    assert ((masks == (60, 230, 60)).all(axis=2)).any() and ((masks == (230, 50, 50)).all(axis=2)).any()
