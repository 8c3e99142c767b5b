"""Two objects on the table, the hand moves one: only that one is ``moving``, however the arm passes.

The renderer's showings have one object; :func:`two_object_showing` renders the same showing (the
object's motion, the hand and the sensor noise drawn from the same seeds) with a second catalogue object
standing still 30 cm to the side (along the table, towards its centre). Run this file as a
script for the eight-showing measurement of docs/VISION.md ("Which object is being moved").
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from vision.frame import RGBDFrame
from vision.segment import segment
from vision.synthetic.catalog import load_catalog
from vision.synthetic.hand import hand_parts
from vision.synthetic.scene import HAND, OBJECT, Surface
from vision.synthetic.sensor import noisy_color, noisy_depth
from vision.synthetic.showing import ShowingConfig, _object_surfaces, _Plan, _stage, showing_seed
from vision.track import ParticleTracker, TrackStatus

F64 = npt.NDArray[np.float64]

STILL = 3  # render label of the still object (the renderer's are background 0, object 1, hand 2)
SIDE = 0.3  # metres between the two objects
# (moved category, instance, session, still category): docs/VISION.md's eight showings
SHOWINGS = [
    ("mug", 1, 1, "cereal_box"),
    ("banana", 1, 2, "bowl"),
    ("mug", 2, 3, "book"),
    ("banana", 2, 4, "apple"),
    ("box_of_cookies", 1, 1, "mug"),
    ("book", 1, 2, "banana"),
    ("apple", 1, 3, "box_of_cookies"),
    ("bowl", 1, 4, "mug"),
]


def two_object_showing(
    moved: str, instance: int, session: int, still: str, n_frames: int = 30, spin: bool = True
) -> list[RGBDFrame]:
    """``render_showing(moved, instance, session)`` with ``still`` (instance 1) standing 30 cm aside.

        ``metadata["mask"]`` is the moved object's visible pixels, ``metadata["still_mask"]`` the still
        one's; ``metadata["still_xy"]`` its world position, ``metadata["moved_xy"]`` the moved one's (and
    ``metadata["moved_position"]`` its 3-D position).
    """
    cfg = ShowingConfig() if spin else ShowingConfig(spin=(0.0, 0.0))
    catalog = load_catalog()
    inst = catalog.category(moved).instance(instance)
    other = catalog.category(still).instance(1)
    _, camera, renderer, shadows = _stage(catalog.root, session, 0, None, cfg.sensor)
    base_seed = showing_seed(moved, instance, session, 0)
    rng = np.random.default_rng(base_seed)
    noise_rng = np.random.default_rng(base_seed ^ 0x5EED)
    plan = _Plan.draw(inst, n_frames, cfg, rng)
    hand = hand_parts(rng)
    still_xy = plan.start + np.array([-SIDE if plan.start[0] > 0 else SIDE, 0.0])
    still_pose = np.eye(4)
    yaw = math.radians(30.0)
    still_pose[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    still_pose[:2, 3] = still_xy
    still_surfaces = [replace(s, label=STILL) for s in _object_surfaces(other, still_pose)]
    frames = []
    for i in range(n_frames):
        pose = plan.object_pose(i)
        surfaces = _object_surfaces(inst, pose) + still_surfaces
        hand_pose = plan.hand_pose(i)
        if hand_pose is not None:
            surfaces += [
                Surface(s.mesh.transformed(hand_pose), s.color, s.texture, s.material, HAND) for s in hand
            ]
        out = renderer.render(surfaces)
        shadow = shadows.shadow(out.surface.depth, out.roi)
        depth = noisy_depth(out.surface, camera.intrinsics.fx, cfg.sensor, noise_rng, shadow)
        color = noisy_color(out.linear, cfg.sensor, noise_rng)
        metadata = {
            "mask": out.labels == OBJECT,
            "still_mask": out.labels == STILL,
            "hand": hand_pose is not None,
            "moved_xy": pose[:2, 3].copy(),
            "moved_position": pose[:3, 3].copy(),
            "still_xy": still_xy,
            "camera_pose": camera.pose.copy(),
        }
        frames.append(RGBDFrame(color, depth, camera.intrinsics, stamp=i / 15.0, metadata=metadata))
    return frames


@dataclass
class Flags:
    """Per frame: the moved and the still object's tracks flagged ``moving``; the truth and the hand."""

    moved: list[bool] = field(default_factory=list)
    still: list[bool] = field(default_factory=list)
    truth: list[bool] = field(default_factory=list)  # the moved object's own extent over the window >= 3 cm
    hand: list[bool] = field(default_factory=list)

    @property
    def still_alone(self) -> int:
        """Frames the still object is the only mover (the dialogue would take it)."""
        return sum(s and not m for m, s in zip(self.moved, self.still, strict=True))

    @property
    def moved_alone(self) -> int:
        """Frames the moved object is the only mover (the dialogue takes it)."""
        return sum(m and not s for m, s in zip(self.moved, self.still, strict=True))

    @property
    def truth_flagged(self) -> int:
        return sum(t and m for t, m in zip(self.truth, self.moved, strict=True))


def _world_xy(position: tuple[float, float, float], camera_pose: F64) -> F64:
    return (camera_pose[:3, :3] @ np.asarray(position) + camera_pose[:3, 3])[:2]


def _extent(positions: list[F64]) -> float:
    p = np.array(positions)
    return float(np.linalg.norm(p[:, None] - p[None], axis=2).max())


def track_flags(frames: list[RGBDFrame]) -> Flags:
    """Run the tracker; each track belongs to the object nearest where it started (world x-y)."""
    tracker = ParticleTracker()
    owner: dict[int, bool] = {}  # track id -> belongs to the moved object
    flags, path = Flags(), list[F64]()
    for frame in frames:
        meta: dict[str, Any] = frame.metadata
        states = [s for s in tracker.step(segment(frame)) if s.status is not TrackStatus.LOST]
        for s in states:
            if s.track_id not in owner:
                xy = _world_xy(s.position, meta["camera_pose"])
                to_moved, to_still = (float(np.linalg.norm(xy - meta[k])) for k in ("moved_xy", "still_xy"))
                owner[s.track_id] = to_moved < to_still
        flags.moved.append(any(s.moving for s in states if owner[s.track_id]))
        flags.still.append(any(s.moving for s in states if not owner[s.track_id]))
        path = [*path[-(tracker.config.motion_window - 1) :], meta["moved_position"]]
        flags.truth.append(_extent(path) >= tracker.config.min_motion)
        flags.hand.append(bool(meta["hand"]))
    return flags


def _row(flags: list[bool]) -> str:
    return "".join("M" if f else "." for f in flags)


@pytest.mark.slow
@pytest.mark.parametrize("showing", [SHOWINGS[1], SHOWINGS[2]], ids=["banana1_s2", "mug2_s3"])
def test_an_arm_passing_a_still_object_does_not_make_it_move(showing: tuple[str, int, int, str]) -> None:
    """Two showings whose arm passes over or next to the still object; objects not turning, so only
    the hand moves anything (before the fix: still object flagged in 19-20 frames, 5-7 of them alone)."""
    flags = track_flags(two_object_showing(*showing, spin=False))
    assert not any(flags.still), f"still object flagged moving: {_row(flags.still)}"
    assert flags.truth_flagged == sum(flags.truth) > 0, f"{_row(flags.moved)} vs truth {_row(flags.truth)}"


def main(spin: bool) -> None:
    """Print per-frame flags (M) of the eight showings and the totals (the table of docs/VISION.md)."""
    total = Flags()
    for showing in SHOWINGS:
        flags = track_flags(two_object_showing(*showing, spin=spin))
        name = "{}{} s{} + {}".format(*showing)
        print(f"{name:28s} moved {_row(flags.moved)} {sum(flags.moved):2d}")
        print(f"{'':28s} truth {_row(flags.truth)} {sum(flags.truth):2d} flagged {flags.truth_flagged}")
        print(f"{'':28s} still {_row(flags.still)} {sum(flags.still):2d} alone {flags.still_alone}")
        print(f"{'':28s} hand  {_row(flags.hand)}", flush=True)
        for mine, theirs in zip(vars(total).values(), vars(flags).values(), strict=True):
            mine.extend(theirs)
    n = len(total.moved)
    print(
        f"spin={spin}: moved flagged {sum(total.moved)}/{n}, truly moved {sum(total.truth)} of which"
        f" flagged {total.truth_flagged}, still flagged {sum(total.still)}/{n}; only mover: moved"
        f" {total.moved_alone}, still {total.still_alone}"
    )


if __name__ == "__main__":
    main(spin="--no-spin" not in sys.argv)
