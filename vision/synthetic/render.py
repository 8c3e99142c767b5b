"""Ray-cast rendering of a scene with Open3D's ``RaycastingScene``, shaded here in NumPy.

Why ray casting and own shading rather than ``OffscreenRenderer``: the renderer needs Vulkan/EGL
drivers this machine lacks, is slower, and gives neither exact per-pixel object ids nor the surface
facts the depth model needs. One ``cast_rays`` call gives depth, the hit geometry and triangle and its
barycentric coordinates; interpolating the meshes' vertex normals and uv with those gives smooth
shading and textures. A second, cheaper ``test_occlusions`` call towards the light gives cast shadows
(objects and the hand shadow the table, which segmentation has to cope with). Lighting is Lambert plus
Blinn-Phong highlights under one directional key light and a hemispherical ambient term, in linear
light, gamma-encoded by the sensor model. Timings are in docs/CORPUS.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import open3d as o3d

from vision.synthetic.scene import BACKGROUND, Camera, Lighting, Surface
from vision.synthetic.sensor import SurfaceInfo
from vision.synthetic.textures import albedo

F64 = npt.NDArray[np.float64]
SHADOW_BIAS = 2e-3


@dataclass
class Rendered:
    """Noise-free render: linear colour, true depth, labels, and what the sensor model needs."""

    linear: npt.NDArray[np.float32]  # (H, W, 3) linear RGB
    labels: npt.NDArray[np.int8]  # (H, W) BACKGROUND / OBJECT / HAND, -1 where nothing was hit
    surface: SurfaceInfo
    roi: tuple[int, int, int, int]  # rows r0:r1, columns c0:c1 that moving surfaces may have changed


@dataclass
class _Shaded:
    """Shading terms of the pixels ``idx`` (flat indices) hit by some surfaces."""

    idx: npt.NDArray[np.int64]
    t: F64
    ambient: F64  # (n, 3) light from the sky term
    direct: F64  # (n, 3) light from the key light if unshadowed (diffuse + highlight)
    points: F64
    normal: F64
    facing: F64
    luminance: F64
    dropout: npt.NDArray[np.float32]
    labels: npt.NDArray[np.int8]


class Renderer:
    """Renders frames of one showing: fixed camera and background, moving object and hand.

    The background (table, wall, floor) is ray cast and shaded once; each frame then casts only the
    rays inside the image box of the moving surfaces, and shadow rays from the background pixels the
    moving surfaces can shadow, so a frame costs little more than the pixels the object and hand cover.
    """

    def __init__(self, background: list[Surface], camera: Camera, lighting: Lighting) -> None:
        self.camera, self.lighting = camera, lighting
        k = camera.intrinsics
        self.shape = (k.height, k.width)
        self.rays = camera.rays().reshape(-1, 6)
        self.view = -self.rays[:, 3:].astype(np.float64)
        self.view /= np.linalg.norm(self.view, axis=1, keepdims=True)
        scene = _scene(background)
        bg = _shade(scene, background, self.rays, np.arange(len(self.rays)), self.view, lighting)
        lit = _lit(scene, bg.points, bg.normal, lighting.direction)
        n, idx = len(self.rays), bg.idx
        # float32: the per-frame copies of these arrays are the bulk of a frame's memory traffic
        self.depth = _scatter(n, idx, bg.t, np.nan, np.float32)
        self.ambient = _scatter(n, idx, bg.ambient, 0.0, np.float32)
        self.direct = _scatter(n, idx, bg.direct, 0.0, np.float32)
        self.lit = _scatter(n, idx, lit, 0.0, np.float32)
        self.linear = self.ambient + self.direct * self.lit[:, None]
        self.cos = _scatter(n, idx, np.abs(bg.facing), 1.0, np.float32)
        self.luminance = _scatter(n, idx, bg.luminance, 1.0, np.float32)
        self.dropout = _scatter(n, idx, bg.dropout, 0.0, np.float32)
        self.labels = _scatter(n, idx, bg.labels, -1, np.int8)
        self.points = _scatter(n, idx, bg.points, 0.0, np.float64)
        self.normal = _scatter(n, idx, bg.normal, 0.0, np.float64)

    def render(self, moving: list[Surface]) -> Rendered:
        """One frame with the ``moving`` surfaces (object, hand) added to the background.

        Only the pixels the moving surfaces cover or shadow are computed; the rest is copied.
        """
        linear, depth, labels = self.linear.copy(), self.depth.copy(), self.labels.copy()
        cos, luminance, dropout = self.cos.copy(), self.luminance.copy(), self.dropout.copy()
        roi = (0, 0, 0, 0)
        if moving:
            scene = _scene(moving)
            roi = self._box(np.concatenate([s.mesh.vertices for s in moving]))
            fg = _shade(scene, moving, self.rays, _box_indices(roi, self.shape), self.view, self.lighting)
            near = ~(fg.t >= depth[fg.idx])  # also where the background had no depth (NaN)
            idx = fg.idx[near]
            lit = _lit(scene, fg.points[near], fg.normal[near], self.lighting.direction)
            linear[idx] = fg.ambient[near] + fg.direct[near] * lit[:, None]
            depth[idx], labels[idx], cos[idx] = fg.t[near], fg.labels[near], np.abs(fg.facing[near])
            luminance[idx], dropout[idx] = fg.luminance[near], fg.dropout[near]
            # background pixels the moving surfaces may shadow: the box of their shadow on the table
            shadow_idx = _box_indices(self._shadow_box(moving), self.shape)
            shadow_idx = shadow_idx[(labels[shadow_idx] == BACKGROUND) & (self.lit[shadow_idx] > 0)]
            lit = _lit(scene, self.points[shadow_idx], self.normal[shadow_idx], self.lighting.direction)
            linear[shadow_idx] = self.ambient[shadow_idx] + self.direct[shadow_idx] * lit[:, None]
        info = SurfaceInfo(
            depth=depth.reshape(self.shape),
            cos_incidence=cos.reshape(self.shape),
            luminance=luminance.reshape(self.shape),
            dropout=dropout.reshape(self.shape),
        )
        return Rendered(linear.reshape(*self.shape, 3), labels.reshape(self.shape), info, roi)

    def _box(self, world: F64) -> tuple[int, int, int, int]:
        """Rows r0:r1 and columns c0:c1 of the image covering the projection of ``world`` points."""
        cam = (world - self.camera.pose[:3, 3]) @ self.camera.pose[:3, :3]
        cam = cam[cam[:, 2] > 0.05]
        k = self.camera.intrinsics
        if len(cam) == 0:
            return (0, 0, 0, 0)
        u = k.fx * cam[:, 0] / cam[:, 2] + k.cx
        v = k.fy * cam[:, 1] / cam[:, 2] + k.cy
        r0, r1 = (
            int(np.clip(np.floor(v.min()) - 1, 0, k.height)),
            int(np.clip(np.ceil(v.max()) + 2, 0, k.height)),
        )
        c0, c1 = (
            int(np.clip(np.floor(u.min()) - 1, 0, k.width)),
            int(np.clip(np.ceil(u.max()) + 2, 0, k.width)),
        )
        return (r0, r1, c0, c1)

    def _shadow_box(self, moving: list[Surface]) -> tuple[int, int, int, int]:
        """Image box of the moving surfaces' shadow projected along the light onto the table plane."""
        pts = np.concatenate([s.mesh.vertices for s in moving])
        d = self.lighting.direction
        along = np.clip(pts[:, 2], 0.0, None) / max(-d[2], 1e-3)
        shadow = pts + along[:, None] * d
        return self._box(np.concatenate([pts, shadow]))


def _scatter(
    n: int, idx: npt.NDArray[np.int64], values: npt.NDArray[Any], fill: float, dtype: type
) -> npt.NDArray[Any]:
    """A per-pixel array of ``n`` entries: ``values`` at ``idx``, ``fill`` elsewhere."""
    out = np.full((n, *values.shape[1:]), fill, dtype=dtype)
    out[idx] = values
    return out


def _box_indices(roi: tuple[int, int, int, int], shape: tuple[int, int]) -> npt.NDArray[np.int64]:
    r0, r1, c0, c1 = roi
    rows, cols = np.arange(r0, r1), np.arange(c0, c1)
    return (rows[:, None] * shape[1] + cols[None, :]).reshape(-1)


def _scene(surfaces: list[Surface]) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    for s in surfaces:
        scene.add_triangles(
            o3d.core.Tensor.from_numpy(s.mesh.vertices.astype(np.float32)),
            o3d.core.Tensor.from_numpy(s.mesh.triangles.astype(np.uint32)),
        )
    return scene


def _shade(
    scene: o3d.t.geometry.RaycastingScene,
    surfaces: list[Surface],
    all_rays: npt.NDArray[np.float32],
    idx: npt.NDArray[np.int64],
    all_view: F64,
    lighting: Lighting,
) -> _Shaded:
    """Cast the rays ``idx`` and shade what they hit (without shadows)."""
    rays = all_rays[idx]
    hit = scene.cast_rays(o3d.core.Tensor.from_numpy(np.ascontiguousarray(rays)))
    t = hit["t_hit"].numpy()
    valid = np.isfinite(t)
    gid = hit["geometry_ids"].numpy().astype(np.int64)[valid]
    prim = hit["primitive_ids"].numpy().astype(np.int64)[valid]
    bary = hit["primitive_uvs"].numpy().astype(np.float64)[valid]
    idx, t, rays, view = idx[valid], t[valid].astype(np.float64), rays[valid], all_view[idx[valid]]
    n = len(idx)
    normal, color = np.zeros((n, 3)), np.zeros((n, 3))
    spec, shin = np.zeros(n), np.ones(n)
    dropout, glare = np.zeros(n, dtype=np.float32), np.zeros(n, dtype=np.float32)
    labels = np.zeros(n, dtype=np.int8)
    for i, s in enumerate(surfaces):
        sel = np.flatnonzero(gid == i)
        if sel.size == 0:
            continue
        tri = s.mesh.triangles[prim[sel]]
        w = np.stack([1.0 - bary[sel, 0] - bary[sel, 1], bary[sel, 0], bary[sel, 1]], axis=1)[:, :, None]
        normal[sel] = (s.mesh.normals[tri] * w).sum(axis=1)
        color[sel] = albedo(np.asarray(s.color), (s.mesh.uv[tri] * w).sum(axis=1), s.texture)
        spec[sel], shin[sel] = s.material.specular, s.material.shininess
        dropout[sel], glare[sel] = s.material.ir_dropout, s.material.glare_dropout
        labels[sel] = s.label
    normal /= np.linalg.norm(normal, axis=1, keepdims=True) + 1e-12
    facing = np.einsum("ij,ij->i", normal, view)
    normal[facing < 0] *= -1.0  # two-sided surfaces: shade the side the camera sees
    points = rays[:, :3] + rays[:, 3:] * t[:, None]
    lin_albedo = color**2.2
    to_light = -lighting.direction
    diffuse = np.clip(normal @ to_light, 0.0, None)
    half = to_light + view
    half /= np.linalg.norm(half, axis=1, keepdims=True)
    highlight = spec * np.clip(np.einsum("ij,ij->i", normal, half), 0.0, 1.0) ** shin
    sky = 0.65 + 0.35 * normal[:, 2]
    ambient = lin_albedo * lighting.ambient * sky[:, None]
    direct = lin_albedo * lighting.color * diffuse[:, None] + lighting.color * highlight[:, None]
    # glare: a strong highlight on a shiny material blinds the depth sensor there
    dropout = np.where(highlight > 0.25, np.maximum(dropout, glare), dropout).astype(np.float32)
    luminance = lin_albedo @ np.array([0.2126, 0.7152, 0.0722])
    return _Shaded(idx, t, ambient, direct, points, normal, facing, luminance, dropout, labels)


def _lit(scene: o3d.t.geometry.RaycastingScene, points: F64, normal: F64, direction: F64) -> F64:
    """1 where a point sees the key light, 0 in shadow (one occlusion ray per light-facing point)."""
    lit = np.zeros(len(points))
    idx = np.flatnonzero(normal @ -direction > 0)
    if idx.size:
        origin = points[idx] + normal[idx] * SHADOW_BIAS
        rays = np.concatenate([origin, np.broadcast_to(-direction, origin.shape)], axis=1).astype(np.float32)
        occluded = scene.test_occlusions(o3d.core.Tensor.from_numpy(rays), tnear=0.0, tfar=10.0).numpy()
        lit[idx] = np.where(occluded, 0.0, 1.0)
    return lit
