"""``apprentice bench vision --baseline-tree DIR``: an older checkout's pipeline timed against this one's.

The timing itself is the bench's business; these tests check that each side really runs its own tree's
pipeline in its own process and that a folder that is no checkout is refused with a typed error.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bridge.benchmarks.vision import ROOT, _cpu_trees, _start_worker

MUG = ROOT / ".." / "shared" / "data" / "pcl" / "table_scene_mug_stereo_textured.pcd"


def _capture() -> Path:
    if not MUG.exists():
        pytest.skip(f"real PCD capture not found: {MUG} (../shared/data/pcl relative to the repo)")
    return MUG


def test_both_trees_time_every_frame() -> None:
    capture = _capture()
    current, older = _cpu_trees(ROOT, [capture, capture], repeats=1)
    assert len(current) == len(older) == 2
    assert all(ms > 0.0 for ms in current + older)


def test_a_worker_imports_its_own_tree(tmp_path: Path) -> None:
    """The virtual env puts this checkout on the path: a tree without a vision package must not fall
    back on it (the baseline would silently be the current code)."""
    (tmp_path / "vision").mkdir()
    (tmp_path / "vision" / "pipeline.py").write_text("")
    with pytest.raises(ValueError, match="did not start"):
        _start_worker(tmp_path, [_capture()])


def test_a_folder_that_is_no_checkout_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not a checkout"):
        _cpu_trees(tmp_path, [_capture()])
