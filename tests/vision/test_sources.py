"""open_source: every scheme yields organised frames, and bad specs or files give clear errors."""

from __future__ import annotations

import importlib.util
import json
import logging
from pathlib import Path

import numpy as np
import pytest

from vision.frame import CameraIntrinsics, RGBDFrame
from vision.recording import Channels, SessionWriter
from vision.sources import Source, SourceError, open_source
from vision.synthetic import render_showing
from vision.synthetic.corpus import CorpusPlan, generate, write_frame

PCL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "pcl"
REAL = ["table_scene_mug_stereo_textured.pcd", "milk_cartoon_all_small_clorox.pcd"]


def test_synthetic_spec_selects_category_instance_and_session() -> None:
    with open_source("synthetic:soda_can/3@4", n_frames=2, seed=1) as source:
        assert isinstance(source, Source)
        frames = list(source)
    assert len(frames) == 2
    meta = frames[0].metadata
    assert (meta["category"], meta["instance"], meta["session"]) == ("soda_can", 3, 4)
    assert frames[0].shape == (480, 640)
    first = next(iter(open_source("synthetic:apple", n_frames=1)))
    assert (first.metadata["instance"], first.metadata["session"]) == (1, 1)
    empty = next(iter(open_source("synthetic:empty@2", n_frames=1)))
    assert not np.asarray(empty.metadata["mask"]).any()


def test_looping_synthetic_source_keeps_time_increasing() -> None:
    source = open_source("synthetic:apple/2", n_frames=2, loop=True)
    stamps = [f.stamp for _, f in zip(range(5), source.frames(), strict=False)]
    assert stamps == sorted(stamps) and len(set(stamps)) == 5


@pytest.mark.parametrize(
    ("spec", "options", "problem"),
    [
        ("webcam:0", {}, "unknown source"),
        ("synthetic:Mug!", {}, "expected synthetic:CATEGORY"),
        ("synthetic:spaceship", {}, "unknown category"),
        ("synthetic:mug/7", {}, "no instance 7"),
        ("synthetic:mug@9", {}, "no session 9"),
        ("synthetic:mug", {"frames": 3}, "unknown option"),
        ("images:", {}, "needs a path"),
        ("pcd:/nonexistent/cloud.pcd", {}, "cloud.pcd"),
        ("replay:/nonexistent/session.mcap", {}, "no such recording"),
        ("images:/nonexistent/folder", {}, "no such folder"),
    ],
)
def test_bad_specs_are_clear_errors(spec: str, options: dict[str, object], problem: str) -> None:
    with pytest.raises(SourceError, match=problem):
        open_source(spec, **options)


@pytest.mark.parametrize("name", REAL)
def test_real_pcd_captures_load_organised(name: str) -> None:
    path = PCL / name
    if not path.exists():
        pytest.skip(f"real captures not available at {PCL}")
    frames = list(open_source(f"pcd:{path}", repeat=2))
    assert len(frames) == 2
    frame = frames[0]
    assert frame.shape == (480, 640) and frame.color.shape == (480, 640, 3)
    nan = np.isnan(frame.depth)
    assert 0 < nan.mean() < 0.9  # missing points kept as NaN, in place
    assert np.nanmedian(frame.depth) > 0.3
    assert frames[1].stamp > frames[0].stamp


def test_truncated_pcd_is_a_source_error(tmp_path: Path) -> None:
    path = tmp_path / "cut.pcd"
    path.write_text("VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 640\nHEIGHT 480\n")
    with pytest.raises(SourceError, match=r"cut\.pcd"):
        open_source(f"pcd:{path}")


def _write_pairs(folder: Path, frames: list[RGBDFrame]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for i, frame in enumerate(frames):
        write_frame(folder, f"{i:03d}", frame)
    k = frames[0].intrinsics
    (folder / "intrinsics.json").write_text(json.dumps(k.__dict__))


def test_generated_corpus_replays_with_its_ground_truth(tmp_path: Path) -> None:
    generate(tmp_path, CorpusPlan(categories=("cup",), sessions=(4,), n_frames=3))
    shown = render_showing("cup", 2, 4, n_frames=3)
    replayed = list(open_source(f"images:{tmp_path / 'cup' / '2' / '4'}"))
    assert len(replayed) == 3
    for original, back in zip(shown, replayed, strict=True):
        np.testing.assert_array_equal(original.color, back.color)
        assert original.depth.tobytes() == back.depth.tobytes()
        for key in ("mask", "hand_mask", "pose"):
            np.testing.assert_array_equal(np.asarray(original.metadata[key]), np.asarray(back.metadata[key]))
        for key in ("category", "instance", "session", "hand", "frame_index"):
            assert original.metadata[key] == back.metadata[key]


def test_image_pairs_replay_with_intrinsics_and_masks(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    shown = list(open_source("synthetic:bowl/2@3", n_frames=2))
    _write_pairs(tmp_path / "pairs", shown)
    frames = list(open_source(f"images:{tmp_path / 'pairs'}"))
    assert len(frames) == 2
    for original, back in zip(shown, frames, strict=True):
        np.testing.assert_array_equal(original.color, back.color)
        np.testing.assert_array_equal(np.isnan(original.depth), np.isnan(back.depth))
        np.testing.assert_allclose(original.depth, back.depth, atol=0.0006)
        np.testing.assert_array_equal(
            np.asarray(original.metadata["mask"]), np.asarray(back.metadata["mask"])
        )
        assert back.intrinsics == original.intrinsics
    # NPY depth in metres, intrinsics passed in, a broken pair skipped with a warning
    npy = tmp_path / "npy"
    npy.mkdir()
    k = CameraIntrinsics(8, 6, 10.0, 10.0, 3.5, 2.5)
    from PIL import Image

    Image.fromarray(np.full((6, 8, 3), 90, np.uint8)).save(npy / "a_color.png")
    np.save(npy / "a_depth.npy", np.full((6, 8), 1.25, np.float32))
    Image.fromarray(np.zeros((6, 9, 3), np.uint8)).save(npy / "b_color.png")
    np.save(npy / "b_depth.npy", np.ones((6, 9), np.float32))
    (npy / "c_color.png").write_bytes(b"not a png")
    np.save(npy / "c_depth.npy", np.ones((6, 8), np.float32))
    with caplog.at_level(logging.WARNING):
        got = list(open_source(f"images:{npy}", intrinsics=k))
    assert len(got) == 1 and float(got[0].depth[0, 0]) == 1.25
    assert "b_color.png: image is 9x6" in caplog.text and "c_color.png: cannot read image" in caplog.text
    with pytest.raises(SourceError, match=r"intrinsics\.json: missing"):
        open_source(f"images:{npy}")


def test_replay_of_a_recording(tmp_path: Path) -> None:
    shown = list(open_source("synthetic:mug", n_frames=3))
    path = tmp_path / "session.mcap"
    with SessionWriter(path, channels=Channels("frames")) as writer:
        for frame in shown:
            writer.write_frame(frame)
    with open_source(f"replay:{path}") as source:
        replayed = list(source)
    assert len(replayed) == 3
    for original, back in zip(shown, replayed, strict=True):
        np.testing.assert_array_equal(original.color, back.color)
        assert original.depth.tobytes() == back.depth.tobytes()  # the corpus depth is whole millimetres


def test_realsense_without_the_driver_says_how_to_install() -> None:
    if importlib.util.find_spec("pyrealsense2") is not None:
        pytest.skip("pyrealsense2 is installed; this checks the message shown without it")
    with pytest.raises(SourceError, match="pip install"):
        open_source("realsense")
