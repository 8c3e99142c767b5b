"""Sessions, the robot's head camera and the static surroundings (table, wall, floor).

World frame: z up, the table top is the plane z = 0, +y points away from the robot across the table.
The head camera stands ``distance`` behind the table centre at ``height`` above the table top and looks
at a point just above the table centre, so objects on the table are 0.6-1.2 m away, as on a Tiago.
The camera frame is OpenCV's (x right, y down, z forward).

A session is a location (table, wall, floor, camera placement) under a lighting; the four sessions
of sessions.yaml mirror the paper's: sunlight and natural light in the living room, artificial and
natural light in the kitchen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from vision.frame import CameraIntrinsics
from vision.synthetic.catalog import RGB, Catalog, CatalogError, Material, resolve_color
from vision.synthetic.shapes import Mesh, box

F64 = npt.NDArray[np.float64]
BACKGROUND, OBJECT, HAND = 0, 1, 2


@dataclass
class Surface:
    """One ray-castable piece of the scene: a mesh in world coordinates and how it looks."""

    mesh: Mesh
    color: RGB
    texture: list[dict[str, Any]]
    material: Material
    label: int = BACKGROUND


@dataclass(frozen=True)
class Camera:
    intrinsics: CameraIntrinsics
    pose: F64  # 4x4 camera -> world

    @classmethod
    def looking_at(cls, intrinsics: CameraIntrinsics, eye: F64, target: F64) -> Camera:
        forward = target - eye
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        pose = np.eye(4)
        pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = right, down, forward, eye
        return cls(intrinsics, pose)

    def rays(self) -> npt.NDArray[np.float32]:
        """(H, W, 6) rays in world coordinates whose hit distance is the camera-frame depth z."""
        k = self.intrinsics
        v, u = np.indices((k.height, k.width), dtype=np.float64)
        d_cam = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u)], axis=-1)
        d_world = d_cam @ self.pose[:3, :3].T
        origin = np.broadcast_to(self.pose[:3, 3], d_world.shape)
        return np.concatenate([origin, d_world], axis=-1).astype(np.float32)


@dataclass(frozen=True)
class Lighting:
    name: str
    direction: F64  # unit vector the light travels along (world)
    color: F64  # linear RGB of the key light, intensity included
    ambient: F64  # linear RGB of the sky/fill light


@dataclass
class Session:
    id: int
    location: str
    lighting: Lighting
    surfaces: list[Surface]
    camera_height: float
    camera_distance: float


def kelvin_to_rgb(kelvin: float) -> F64:
    """Approximate linear RGB (max 1) of a black body at ``kelvin`` (Tanner Helland's fit)."""
    t = kelvin / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = (
        99.4708025861 * math.log(t) - 161.1195681661
        if t <= 66
        else 288.1221695283 * (t - 60) ** -0.0755148492
    )
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * math.log(t - 10) - 305.0447927307)
    rgb = np.clip(np.array([r, g, b]) / 255.0, 0.0, 1.0) ** 2.2
    return rgb / rgb.max()


def _white_balanced(kelvin: float, strength: float = 0.6) -> F64:
    """Light colour after a camera's partial auto white balance (towards 5500 K)."""
    rgb = kelvin_to_rgb(kelvin) / kelvin_to_rgb(5500.0)
    rgb = rgb / rgb.mean()
    return (1 - strength) * rgb + strength * np.ones(3)


def session_ids(catalog: Catalog) -> list[int]:
    return sorted(int(k) for k in catalog.sessions.get("list", {}))


def load_session(catalog: Catalog, session_id: int) -> Session:
    """The environment of one session, built from sessions.yaml."""
    where = f"{catalog.root / 'sessions.yaml'}"
    table = catalog.sessions.get("list", {})
    entry = table.get(session_id, table.get(str(session_id)))
    if not isinstance(entry, dict):
        raise CatalogError(f"{where}: no session {session_id} (sessions: {session_ids(catalog)})")
    try:
        loc = catalog.sessions["locations"][entry["location"]]
        light = catalog.sessions["lightings"][entry["lighting"]]
    except (KeyError, TypeError) as exc:
        raise CatalogError(f"{where}: session {session_id} refers to an undefined {exc}") from None
    lighting = _lighting(entry["lighting"], light)
    surfaces = [_surface(catalog, loc, name, where) for name in ("table", "wall", "floor")]
    camera = loc.get("camera", {})
    return Session(
        session_id,
        str(entry["location"]),
        lighting,
        surfaces,
        float(camera.get("height", 0.55)),
        float(camera.get("distance", 0.7)),
    )


def _lighting(name: str, spec: dict[str, Any]) -> Lighting:
    direction = np.asarray(spec.get("direction", [0.3, 0.4, -1.0]), dtype=np.float64)
    direction /= np.linalg.norm(direction)
    key = _white_balanced(float(spec.get("temperature", 5500))) * float(spec.get("intensity", 1.0))
    ambient = _white_balanced(float(spec.get("ambient_temperature", 7000))) * float(spec.get("ambient", 0.3))
    return Lighting(name, direction, key, ambient)


def _surface(catalog: Catalog, loc: dict[str, Any], name: str, where: str) -> Surface:
    spec = loc.get(name)
    if not isinstance(spec, dict):
        raise CatalogError(f"{where}: location needs a {name!r} mapping")
    colour = resolve_color(spec.get("color", "white"), {}, catalog.palette, f"{where} {name}")
    layers = [
        {
            k: (resolve_color(v, {}, catalog.palette, f"{where} {name}") if k.startswith("color") else v)
            for k, v in layer.items()
        }
        for layer in spec.get("texture", [])
    ]
    material = catalog.materials.get(spec.get("material", "matte"), Material())
    if name == "table":
        w, d = spec.get("size", [1.2, 0.8])
        mesh = box([w, d, 0.04]).transformed(_translate(0.0, 0.0, -0.02))
    elif name == "wall":
        y = float(spec.get("distance", 1.4))
        mesh = box([6.0, 0.02, 3.0]).transformed(_translate(0.0, y, 0.0))
    else:
        z = -float(spec.get("depth", 0.72))
        mesh = box([6.0, 4.0, 0.02]).transformed(_translate(0.0, 0.5, z - 0.01))
    return Surface(mesh, colour, layers, material, BACKGROUND)


def _translate(x: float, y: float, z: float) -> F64:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def head_camera(
    session: Session, rng: np.random.Generator, intrinsics: CameraIntrinsics | None = None
) -> Camera:
    """The head camera of one showing: the session's placement with a little head-pose jitter."""
    k = intrinsics or CameraIntrinsics.default()
    eye = np.array(
        [
            rng.uniform(-0.04, 0.04),
            -session.camera_distance + rng.uniform(-0.03, 0.03),
            session.camera_height + rng.uniform(-0.02, 0.02),
        ]
    )
    target = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.02, 0.04), 0.04])
    return Camera.looking_at(k, eye, target)
