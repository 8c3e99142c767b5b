"""Real object views in the evaluation: the view-folder layouts, their limits, few-view recognition,
and ``apprentice eval --data images:DIR`` on a few COIL-100 objects (skipped without ../shared)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from gwr import Learner, LearnerConfig
from gwr.evaluation import EvaluationError, FeatureSet, FewViewConfig, few_view
from vision.sources import images
from vision.sources.images import ViewFolderError, list_view_files, read_view_folder

COIL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "coil100"


def _blob(colour: tuple[int, int, int], shift: int, size: int = 64) -> np.ndarray:
    """A coloured square on a black background (COIL-like), moved by ``shift`` pixels."""
    image = np.zeros((size, size, 3), np.uint8)
    image[16 + shift : 44 + shift, 12:40] = colour
    return image


def _nested(root: Path, views: int = 8) -> Path:
    for category, colour in (("apple", (200, 30, 30)), ("lime", (40, 200, 40))):
        folder = root / category / "1"
        folder.mkdir(parents=True)
        for v in range(views):
            Image.fromarray(_blob(colour, v % 4)).save(folder / f"{v:02d}.png")
    depth = np.where(_blob((1, 1, 1), 0)[..., 0] > 0, 700, 0).astype(np.uint16)
    Image.fromarray(depth).save(root / "apple" / "1" / "00.depth.png")
    return root


def test_nested_layout_gives_crops_sessions_and_flat_normals(tmp_path: Path) -> None:
    views = read_view_folder(_nested(tmp_path))
    assert len(views.views) == 16 and sorted(set(views.labels)) == ["apple", "lime"]
    assert set(views.instances) == {"apple/1", "lime/1"}
    assert views.sessions[:8] == ["1", "1", "2", "2", "3", "3", "4", "4"]  # quarters of the showing
    colour_only = views.views[9]
    assert colour_only.color.shape == colour_only.normals.shape == (224, 224, 3)
    assert tuple(colour_only.normals[112, 112]) == (128, 128, 0)  # a flat surface facing the camera
    assert colour_only.extents is None and views.views[0].extents is not None  # depth: measured size
    assert views.views[0].depth_measured and not colour_only.depth_measured  # flat normals: a stand-in
    assert abs(int(colour_only.color[112, 112, 1]) - 200) < 10  # the object fills the crop's centre


def test_coil_names_and_category_filter(tmp_path: Path) -> None:
    for obj in (1, 2):
        for angle in (0, 5, 10, 355):
            Image.fromarray(_blob((50 * obj, 90, 160), angle % 3)).save(tmp_path / f"obj{obj}__{angle}.png")
    files = list_view_files(tmp_path)
    assert {f.category for f in files} == {"obj1", "obj2"}
    views = read_view_folder(tmp_path, categories=["obj2"])
    assert views.labels == ["obj2"] * 4 and views.sessions == ["1", "2", "3", "4"]  # by angle
    assert not any(v.depth_measured for v in views.views)  # photographs: no depth, no normals stream
    with pytest.raises(ViewFolderError, match="no views of obj9"):
        read_view_folder(tmp_path, categories=["obj9"])


def test_folder_limits_are_clear_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ViewFolderError, match="no such folder"):
        read_view_folder(tmp_path / "missing")
    with pytest.raises(ViewFolderError, match="no views"):
        read_view_folder(tmp_path)
    root = _nested(tmp_path / "data", views=2)
    os.symlink("/etc/hostname", root / "lime" / "1" / "zz.png")  # not a regular file: ignored
    assert len(read_view_folder(root).views) == 4
    (root / "lime" / "1" / "bad.png").write_bytes(b"not a png")
    with pytest.raises(ViewFolderError, match="cannot read image"):
        read_view_folder(root)
    (root / "lime" / "1" / "bad.png").unlink()
    monkeypatch.setattr(images, "MAX_VIEW_FILE_BYTES", 64)
    with pytest.raises(ViewFolderError, match="byte limit"):
        read_view_folder(root)


def test_eval_cli_on_a_bad_folder_is_polite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from bridge.cli import main

    code = main(["eval", "teacher", "--data", f"images:{tmp_path}", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "no views" in err and "Traceback" not in err
    assert main(["eval", "teacher", "--data", "pictures", "--out", str(tmp_path / "out")]) == 2
    assert "--data must be" in capsys.readouterr().err


def _clusters(classes: int, views: int, spread: float, seed: int = 0) -> FeatureSet:
    rng = np.random.default_rng(seed)
    centres = rng.normal(size=(classes, 32)) * 3.0
    x = np.concatenate([c + spread * rng.normal(size=(views, 32)) for c in centres])
    labels = [f"c{i}" for i in range(classes) for _ in range(views)]
    return FeatureSet.build(x, labels, labels, ["1"] * len(labels))


def test_few_view_recognises_separable_classes_and_not_noise() -> None:
    learner = lambda: Learner(LearnerConfig())  # noqa: E731
    good = few_view(_clusters(5, 12, 0.3), learner, FewViewConfig(runs=2))
    assert good["accuracy_mean"] > 0.95 and good["queries_per_run"] == 5 * 8
    noise = few_view(_clusters(5, 12, 50.0), learner, FewViewConfig(runs=2))
    assert noise["accuracy_mean"] < 0.5
    with pytest.raises(EvaluationError, match="more than 4 views"):
        few_view(_clusters(3, 4, 0.3), learner)


def test_eval_on_coil_objects(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Three real COIL-100 objects through ``apprentice eval --data images:DIR`` (hand-made features:
    fast; the ImageNet figures are in docs/FEATURES.md)."""
    if not (COIL / "obj1__0.png").exists():
        pytest.skip(f"COIL-100 views not found: {COIL} (../shared/data/coil100 relative to the repo)")
    from bridge.cli import main

    args = ["--data", f"images:{COIL}", "--categories", "obj1,obj2,obj3", "--features", "handmade",
            "--standardize", "self", "--cache-dir", str(tmp_path / "cache"), "--runs", "2", "--no-plots",
            "--json", "--out", str(tmp_path)]  # fmt: skip
    assert main(["eval", "fewview", *args]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["corpus"]["categories"] == 3 and result["corpus"]["views"] == 216
    assert result["corpus"]["data"].startswith("images:") and result["queries_per_run"] == 216 - 12
    assert result["accuracy_mean"] > 0.8  # three distinct real objects, colour histograms suffice
