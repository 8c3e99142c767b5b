"""Generate the corpus once to a directory and reuse it: one folder per showing, skipped when current.

Layout (the ``images:`` source reads a showing folder directly)::

    DIR/manifest.json                                what was generated, with which definitions
    DIR/<category>/<instance>/<session>/intrinsics.json
    DIR/<category>/<instance>/<session>/000_color.png    RGB8
    DIR/<category>/<instance>/<session>/000_depth.png    uint16 millimetres, 0 = missing
    DIR/<category>/<instance>/<session>/000_mask.png     255 = object (ground truth)
    DIR/<category>/<instance>/<session>/000_hand.png     255 = hand
    DIR/<category>/<instance>/<session>/showing.json     per-frame ground truth, written last

A showing is current when its ``showing.json`` carries the fingerprint of the definitions it was made
from (the category file, palette, materials, sessions and the generator version), so editing one
category regenerates only that category, and an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from vision.frame import RGBDFrame
from vision.synthetic.catalog import Catalog, load_catalog
from vision.synthetic.scene import session_ids
from vision.synthetic.showing import iter_showing

log = logging.getLogger(__name__)
GENERATOR_VERSION = 1


@dataclass(frozen=True)
class ShowingKey:
    category: str
    instance: int
    session: int

    def folder(self, root: Path) -> Path:
        return root / self.category / str(self.instance) / str(self.session)


@dataclass(frozen=True)
class CorpusPlan:
    """Which showings to make: categories (default: every main one), sessions, frames per showing."""

    categories: tuple[str, ...] = ()
    base: bool = False
    sessions: tuple[int, ...] = ()
    n_frames: int = 30
    seed: int = 0

    def showings(self, catalog: Catalog) -> list[ShowingKey]:
        ids = self.categories or tuple(catalog.ids(base=self.base))
        sessions = self.sessions or tuple(session_ids(catalog))
        return [
            ShowingKey(c, inst.id, s) for c in ids for inst in catalog.category(c).instances for s in sessions
        ]


def fingerprint(catalog: Catalog, category: str, plan: CorpusPlan) -> str:
    """Hash of everything a showing of ``category`` depends on."""
    h = hashlib.sha256(f"v{GENERATOR_VERSION}/{plan.n_frames}/{plan.seed}".encode())
    files = [Path(catalog.category(category).source)] + [
        catalog.root / name for name in ("palette.yaml", "materials.yaml", "sessions.yaml")
    ]
    for path in files:
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def generate(
    out: str | Path,
    plan: CorpusPlan | None = None,
    base_dir: str | Path | None = None,
    on_showing: Callable[[ShowingKey, bool], None] | None = None,
) -> dict[str, int]:
    """Write every showing of ``plan`` under ``out``; returns counts of showings made and reused.

    ``on_showing(key, reused)`` is called after each showing (for progress display).
    """
    plan = plan or CorpusPlan()
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    catalog = load_catalog(base_dir)
    made = reused = frames = 0
    for key in plan.showings(catalog):
        stamp = fingerprint(catalog, key.category, plan)
        folder = key.folder(root)
        current = _current(folder, stamp)
        if current:
            reused += 1
        else:
            frames += _write_showing(folder, key, stamp, plan, base_dir)
            made += 1
        if on_showing:
            on_showing(key, current)
    summary = {"showings_made": made, "showings_reused": reused, "frames_written": frames}
    manifest = {
        "generator_version": GENERATOR_VERSION,
        "plan": plan.__dict__ | {"categories": list(plan.categories)},
    }
    (root / "manifest.json").write_text(json.dumps(manifest | summary, indent=2, default=list))
    return summary


def _current(folder: Path, stamp: str) -> bool:
    try:
        return json.loads((folder / "showing.json").read_text()).get("fingerprint") == stamp
    except (OSError, ValueError):
        return False


def _write_showing(
    folder: Path, key: ShowingKey, stamp: str, plan: CorpusPlan, base_dir: str | Path | None
) -> int:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "showing.json").unlink(missing_ok=True)
    records = []
    first: RGBDFrame | None = None
    for frame in iter_showing(
        key.category, key.instance, key.session, plan.n_frames, plan.seed, base_dir=base_dir
    ):
        first = first or frame
        i = int(frame.metadata["frame_index"])  # type: ignore[call-overload]
        write_frame(folder, f"{i:03d}", frame)
        records.append(_record(frame))
    assert first is not None
    k = first.intrinsics
    (folder / "intrinsics.json").write_text(json.dumps(k.__dict__))
    doc = {"fingerprint": stamp, **key.__dict__, "frames": records}
    (folder / "showing.json").write_text(json.dumps(doc))
    return len(records)


def write_frame(folder: Path, name: str, frame: RGBDFrame) -> None:
    """Colour, 16-bit depth (mm) and, when present, mask and hand mask PNGs of one frame."""
    Image.fromarray(frame.color).save(folder / f"{name}_color.png", compress_level=1)
    mm = np.clip(np.rint(np.nan_to_num(frame.depth, nan=0.0) * 1000.0), 0, 65535).astype(np.uint16)
    Image.fromarray(mm).save(folder / f"{name}_depth.png", compress_level=1)
    for key, suffix in (("mask", "mask"), ("hand_mask", "hand")):
        mask = frame.metadata.get(key)
        if isinstance(mask, np.ndarray):
            Image.fromarray(mask.astype(np.uint8) * 255).save(folder / f"{name}_{suffix}.png")


def _record(frame: RGBDFrame) -> dict[str, object]:
    meta = frame.metadata
    pose = meta["pose"]
    assert isinstance(pose, np.ndarray)
    return {
        "index": meta["frame_index"],
        "stamp": frame.stamp,
        "pose": pose.tolist(),
        "hand": meta["hand"],
        "location": meta["location"],
        "lighting": meta["lighting"],
    }


def iter_showing_dirs(root: str | Path) -> Iterator[Path]:
    """Every generated showing folder under ``root``."""
    yield from sorted(p.parent for p in Path(root).glob("*/*/*/showing.json"))
