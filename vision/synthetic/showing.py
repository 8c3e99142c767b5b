"""A showing: the frames the robot sees while a user presents one object instance in one session.

The object stands on the table and turns through ``spin`` degrees over the showing. In the middle part
of it a hand reaches in from the user's side (far side or either end of the table), grabs the object,
lifts it a little, tilts and shifts it, puts it down and withdraws; so trackers see occlusion by the
hand, motion and a hand touching the object, and maskers see a hand connected to the object.

Everything is derived from a seed built from (category, instance, session, seed), so a showing is
reproducible bit for bit; the sensor noise has its own generator, so ``SensorConfig.ideal()`` renders
the same geometry without noise.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from vision.frame import CameraIntrinsics, RGBDFrame
from vision.synthetic.catalog import InstanceDef, load_catalog
from vision.synthetic.hand import grasp_pose, hand_parts
from vision.synthetic.render import Renderer
from vision.synthetic.scene import HAND, OBJECT, Camera, Session, Surface, head_camera, load_session
from vision.synthetic.sensor import SensorConfig, ShadowCache, noisy_color, noisy_depth

F64 = npt.NDArray[np.float64]
FPS = 15.0


@dataclass(frozen=True)
class ShowingConfig:
    """How a showing moves; fractions are of the showing's length."""

    hand_start: float = 0.3
    hand_end: float = 0.8
    reach_frames: int = 3  # frames the hand takes to come in (and to leave)
    lift: tuple[float, float] = (0.01, 0.04)  # metres
    tilt: tuple[float, float] = (4.0, 14.0)  # degrees
    shift: tuple[float, float] = (0.03, 0.09)  # metres
    spin: tuple[float, float] = (120.0, 300.0)  # degrees over the showing
    with_hand: bool = True
    sensor: SensorConfig = field(default_factory=SensorConfig)


def showing_seed(category: str, instance: int, session: int, seed: int) -> int:
    """A stable seed (independent of Python's hash randomisation)."""
    return zlib.crc32(f"{category}/{instance}@{session}#{seed}".encode())


def render_showing(
    category: str,
    instance: int = 1,
    session: int = 1,
    n_frames: int = 30,
    seed: int = 0,
    config: ShowingConfig | None = None,
    base_dir: str | Path | None = None,
    intrinsics: CameraIntrinsics | None = None,
) -> list[RGBDFrame]:
    """Render one showing; each frame's metadata carries the ground truth.

    ``metadata``: ``mask`` and ``hand_mask`` (bool H x W, visible pixels of the object / of the hand,
    whether or not depth is missing there), ``category``, ``instance``, ``session``, ``location``,
    ``lighting``, ``pose`` (4x4 object -> camera), ``camera_pose`` (4x4 camera -> world), ``hand``
    (whether the hand is in the scene), ``frame_index``, ``seed``.
    ``category="empty"`` renders the bare table (no object, no hand).
    """
    return list(iter_showing(category, instance, session, n_frames, seed, config, base_dir, intrinsics))


def iter_showing(
    category: str,
    instance: int = 1,
    session: int = 1,
    n_frames: int = 30,
    seed: int = 0,
    config: ShowingConfig | None = None,
    base_dir: str | Path | None = None,
    intrinsics: CameraIntrinsics | None = None,
) -> Iterator[RGBDFrame]:
    """Like :func:`render_showing` but one frame at a time (a source streams these)."""
    cfg = config or ShowingConfig()
    if n_frames < 1:
        raise ValueError(f"n_frames must be at least 1, got {n_frames}")
    catalog = load_catalog(base_dir)
    inst = None if category == "empty" else catalog.category(category).instance(instance)
    env, camera, renderer, shadows = _stage(catalog.root, session, seed, intrinsics, cfg.sensor)
    base_seed = showing_seed(category, instance, session, seed)
    rng = np.random.default_rng(base_seed)
    noise_rng = np.random.default_rng(base_seed ^ 0x5EED)
    plan = _Plan.draw(inst, n_frames, cfg, rng) if inst is not None else None
    hand = hand_parts(rng) if inst is not None and cfg.with_hand else []
    world_to_cam = np.linalg.inv(camera.pose)
    for i in range(n_frames):
        surfaces: list[Surface] = []
        pose = np.eye(4)
        hand_in = False
        if inst is not None and plan is not None:
            pose = plan.object_pose(i)
            surfaces += _object_surfaces(inst, pose)
            hand_pose = plan.hand_pose(i) if hand else None
            if hand_pose is not None:
                hand_in = True
                surfaces += [
                    Surface(s.mesh.transformed(hand_pose), s.color, s.texture, s.material, HAND) for s in hand
                ]
        out = renderer.render(surfaces)
        shadow = shadows.shadow(out.surface.depth, out.roi) if cfg.sensor.enabled else None
        depth = noisy_depth(out.surface, camera.intrinsics.fx, cfg.sensor, noise_rng, shadow)
        color = noisy_color(out.linear, cfg.sensor, noise_rng)
        yield RGBDFrame(
            color,
            depth,
            camera.intrinsics,
            stamp=i / FPS,
            frame_id="head_camera",
            metadata={
                "mask": out.labels == OBJECT,
                "hand_mask": out.labels == HAND,
                "category": category,
                "instance": instance if inst is not None else 0,
                "session": session,
                "location": env.location,
                "lighting": env.lighting.name,
                "pose": world_to_cam @ pose,
                "camera_pose": camera.pose.copy(),
                "hand": hand_in,
                "frame_index": i,
                "seed": seed,
            },
        )


@lru_cache(maxsize=4)
def _stage(
    root: Path, session: int, seed: int, intrinsics: CameraIntrinsics | None, sensor: SensorConfig
) -> tuple[Session, Camera, Renderer, ShadowCache]:
    """Session, head camera and pre-rendered background of (session, seed), shared by its showings.

    The robot stands still during a session, as in the paper's data collection, so every object of a
    session is seen from the same head pose (drawn from the session and seed); that also lets the
    background be ray cast and shaded once for all of them.
    """
    env = load_session(load_catalog(root), session)
    camera = head_camera(
        env, np.random.default_rng(zlib.crc32(f"camera@{session}#{seed}".encode())), intrinsics
    )
    renderer = Renderer(env.surfaces, camera, env.lighting)
    shadows = ShadowCache(renderer.render([]).surface.depth, camera.intrinsics.fx, sensor)
    return env, camera, renderer, shadows


def _object_surfaces(inst: InstanceDef, pose: F64) -> list[Surface]:
    return [
        Surface(mesh.transformed(pose), part.color, part.texture, part.material, OBJECT)
        for mesh, part in zip(inst.meshes(), inst.parts, strict=True)
    ]


def _smooth(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * (3 - 2 * x)


@dataclass
class _Plan:
    """The drawn motion of one showing (object pose and hand pose per frame)."""

    n: int
    start: F64  # (x, y) on the table
    shift: F64
    yaw0: float
    spin: float
    lift: float
    tilt: float
    tilt_axis: float
    hand_frames: tuple[int, int]
    reach: int
    azimuth: float
    elevation: float
    radius: float
    grip_height: float
    corners: F64  # (8, 3) corners of the object's bounding box in its own frame

    @classmethod
    def draw(cls, inst: InstanceDef, n: int, cfg: ShowingConfig, rng: np.random.Generator) -> _Plan:
        extent = inst.extent()
        half = (extent[1, :2] - extent[0, :2]) / 2
        radius = float(half.min() + np.linalg.norm(half)) / 2  # between a face and a corner of the box
        height = float(extent[1, 2])
        direction = rng.uniform(0, 2 * math.pi)
        azimuth = float(rng.choice([rng.uniform(35, 145), rng.uniform(-20, 20), rng.uniform(160, 200)]))
        return cls(
            n=n,
            start=np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.06, 0.08)]),
            shift=rng.uniform(*cfg.shift) * np.array([math.cos(direction), math.sin(direction) * 0.6]),
            yaw0=rng.uniform(0, 360),
            spin=rng.uniform(*cfg.spin) * rng.choice([-1, 1]),
            lift=rng.uniform(*cfg.lift),
            tilt=rng.uniform(*cfg.tilt),
            tilt_axis=rng.uniform(0, 360),
            hand_frames=(round(cfg.hand_start * n), round(cfg.hand_end * n)),
            reach=cfg.reach_frames,
            azimuth=azimuth,
            elevation=rng.uniform(15, 35),
            radius=radius,
            grip_height=float(np.clip(0.6 * height, 0.045, 0.12)),  # the palm stays clear of the table
            corners=np.array([[x, y, z] for x in extent[:, 0] for y in extent[:, 1] for z in extent[:, 2]]),
        )

    def _held(self, i: int) -> float:
        """0 when the object rests, 1 while the hand holds it up, smooth in between."""
        a, b = self.hand_frames
        span = max(b - a - 2 * self.reach, 1)
        return (
            math.sin(math.pi * _smooth((i - a - self.reach) / span))
            if a + self.reach <= i < b - self.reach
            else 0.0
        )

    def object_pose(self, i: int) -> F64:
        t = i / max(self.n - 1, 1)
        a, b = self.hand_frames
        moved = _smooth((i - a - self.reach) / max(b - a - 2 * self.reach, 1))
        held = self._held(i)
        rot = Rotation.from_euler("z", self.yaw0 + self.spin * t, degrees=True)
        axis = np.array([math.cos(math.radians(self.tilt_axis)), math.sin(math.radians(self.tilt_axis)), 0.0])
        tilt = Rotation.from_rotvec(axis * math.radians(self.tilt * held))
        pose = np.eye(4)
        pose[:3, :3] = (tilt * rot).as_matrix()
        xy = self.start + self.shift * moved
        # a tilted object is lifted so that no corner of its box goes through the table
        lowest = float((pose[:3, :3] @ self.corners.T)[2].min())
        pose[:3, 3] = (xy[0], xy[1], self.lift * held + max(0.0, -lowest))
        return pose

    def hand_pose(self, i: int) -> F64 | None:
        a, b = self.hand_frames
        if not a <= i < b:
            return None
        obj = self.object_pose(i)
        target = obj[:3, 3] + np.array([0.0, 0.0, self.grip_height])
        pose = grasp_pose(target, self.radius, self.azimuth, self.elevation)
        # reaching in / withdrawing: back along the arm from outside the table
        away = min(i - a + 1, b - i) / (self.reach + 1)
        if away < 1.0:
            back = -pose[:3, 0] * 0.35 * (1.0 - away)
            pose[:3, 3] += back
        return pose


__all__ = ["ShowingConfig", "iter_showing", "render_showing", "showing_seed"]
