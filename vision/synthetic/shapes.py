"""Triangle meshes of the primitives that scene definitions compose objects from.

Every builder returns a :class:`Mesh` in the part's own frame, with smooth per-vertex normals (creases
duplicate vertices, so a cylinder's rim stays sharp) and per-vertex texture coordinates ``uv`` in [0, 1]:
``u`` runs around the axis (or across a box face), ``v`` along it. Textures are painted in ``uv`` so they
wrap around the object and move with it, unlike a pattern computed in image space.

Revolved shapes (cylinder, cone, sphere, ellipsoid, capsule and the general ``lathe``) share one
generator: a profile of (radius, z) points swept around z. The profile runs from the axis at the bottom,
outwards and up; the material lies on its left, so the outward normal of a segment (dr, dz) is (dz, -dr).
An open container is a profile that comes back down inside: the cavity is then visible from above.
Triangle winding is irrelevant: the ray caster hits both sides and shading uses these vertex normals.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
CREASE_DEG = 35.0  # profile corners sharper than this keep separate normals


class ShapeError(ValueError):
    """A part definition asks for an unknown shape or gives unusable dimensions."""


@dataclass
class Mesh:
    """Vertices (N, 3), triangles (M, 3) int, unit normals (N, 3), texture coordinates (N, 2)."""

    vertices: FloatArray
    triangles: npt.NDArray[np.int64]
    normals: FloatArray
    uv: FloatArray

    def transformed(self, matrix: FloatArray) -> Mesh:
        """The mesh moved by a 4x4 affine matrix (normals by the inverse transpose, renormalised)."""
        lin = matrix[:3, :3]
        vertices = self.vertices @ lin.T + matrix[:3, 3]
        normals = self.normals @ np.linalg.inv(lin)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True) + 1e-12
        return Mesh(vertices, self.triangles, normals, self.uv)

    @staticmethod
    def concatenate(meshes: Sequence[Mesh]) -> Mesh:
        offsets = np.cumsum([0] + [len(m.vertices) for m in meshes[:-1]])
        return Mesh(
            np.concatenate([m.vertices for m in meshes]),
            np.concatenate([m.triangles + off for m, off in zip(meshes, offsets, strict=True)]),
            np.concatenate([m.normals for m in meshes]),
            np.concatenate([m.uv for m in meshes]),
        )


def lathe(profile: Sequence[Sequence[float]], segments: int = 48) -> Mesh:
    """Revolve a (radius, z) profile around the z axis."""
    pts = np.asarray(profile, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or (pts[:, 0] < 0).any():
        raise ShapeError("a lathe profile needs at least two [radius, z] points with radius >= 0")
    rings, ring_normals, ring_v = _profile_rings(pts)
    theta = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    cos, sin = np.cos(theta), np.sin(theta)
    n_rings, n_around = len(rings), segments + 1
    r, z = rings[:, 0:1], rings[:, 1:2]
    vertices = np.stack([r * cos, r * sin, np.broadcast_to(z, r.shape[:1] + cos.shape)], axis=-1)
    nr, nz = ring_normals[:, 0:1], ring_normals[:, 1:2]
    normals = np.stack([nr * cos, nr * sin, np.broadcast_to(nz, nr.shape[:1] + cos.shape)], axis=-1)
    uv = np.stack(np.broadcast_arrays(theta[None, :] / (2 * math.pi), ring_v[:, None]), axis=-1)
    tris = []
    for i in range(n_rings - 1):
        if rings[i, 2] != rings[i + 1, 2]:  # a crease: consecutive rings belong to different strips
            continue
        a = i * n_around + np.arange(segments)
        b = a + n_around
        tris.append(np.stack([a, a + 1, b + 1], axis=1))
        tris.append(np.stack([a, b + 1, b], axis=1))
    return Mesh(
        vertices.reshape(-1, 3),
        np.concatenate(tris).astype(np.int64),
        normals.reshape(-1, 3),
        uv.reshape(-1, 2),
    )


def _profile_rings(pts: FloatArray) -> tuple[npt.NDArray[np.float64], FloatArray, FloatArray]:
    """Profile vertices as rings (r, z, strip), their (nr, nz) normals and arc-length ``v`` in [0, 1].

    Corners sharper than CREASE_DEG start a new strip so their normals are not averaged.
    """
    seg = np.diff(pts, axis=0)
    length = np.linalg.norm(seg, axis=1)
    keep = length > 1e-9
    pts = np.concatenate([pts[:1], pts[1:][keep]])
    seg, length = seg[keep], length[keep]
    tangent = seg / length[:, None]
    seg_normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)
    arc = np.concatenate([[0.0], np.cumsum(length)]) / max(length.sum(), 1e-9)
    rings, normals, vs = [], [], []
    strip = 0
    for i in range(len(pts)):
        before = seg_normal[i - 1] if i > 0 else None
        after = seg_normal[i] if i < len(seg_normal) else None
        if before is not None and after is not None:
            cos_turn = float(np.clip(before @ after, -1.0, 1.0))
            if math.degrees(math.acos(cos_turn)) > CREASE_DEG:
                rings.append((*pts[i], strip))
                normals.append(before)
                vs.append(arc[i])
                strip += 1
                rings.append((*pts[i], strip))
                normals.append(after)
                vs.append(arc[i])
                continue
            n = before + after
        else:
            n = before if after is None else after
        assert n is not None
        rings.append((*pts[i], strip))
        normals.append(n / (np.linalg.norm(n) + 1e-12))
        vs.append(arc[i])
    return np.asarray(rings), np.asarray(normals), np.asarray(vs)


def _arc(radius_r: float, radius_z: float, start: float, stop: float, z0: float, n: int) -> list[list[float]]:
    angles = np.linspace(math.radians(start), math.radians(stop), n)
    return [[radius_r * math.cos(a), z0 + radius_z * math.sin(a)] for a in angles]


def cylinder(radius: float, height: float, segments: int = 48) -> Mesh:
    h = height / 2
    return lathe([[0, -h], [radius, -h], [radius, h], [0, h]], segments)


def cone(radius: float, height: float, top_radius: float = 0.0, segments: int = 48) -> Mesh:
    h = height / 2
    return lathe([[0, -h], [radius, -h], [top_radius, h], [0, h]], segments)


def ellipsoid(radii: Sequence[float], segments: int = 40) -> Mesh:
    a, b, c = (float(x) for x in radii)
    mesh = lathe(_arc(a, c, -90, 90, 0.0, segments // 2 + 1), segments)
    return mesh.transformed(np.diag([1.0, b / a, 1.0, 1.0]))


def sphere(radius: float, segments: int = 40) -> Mesh:
    return ellipsoid([radius, radius, radius], segments)


def capsule(radius: float, length: float, segments: int = 32) -> Mesh:
    """A cylinder of ``length`` (between the cap centres) with hemispherical ends, along z."""
    h = length / 2
    bottom = _arc(radius, radius, -90, 0, -h, 9)
    top = _arc(radius, radius, 0, 90, h, 9)
    return lathe(bottom + top, segments)


def box(size: Sequence[float]) -> Mesh:
    """An axis-aligned box centred on the origin; each face has its own uv square."""
    half = np.asarray(size, dtype=np.float64) / 2
    vertices: list[FloatArray] = []
    normals: list[FloatArray] = []
    uvs: list[tuple[float, float]] = []
    tris: list[tuple[int, int, int]] = []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u_axis, v_axis = [a for a in range(3) if a != axis]
            n = np.zeros(3)
            n[axis] = sign
            base = len(vertices)
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis] = sign * half[axis]
                p[u_axis] = du * half[u_axis]
                p[v_axis] = dv * half[v_axis]
                vertices.append(p)
                normals.append(n)
                uvs.append(((du + 1) / 2, (dv + 1) / 2))
            tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return Mesh(np.asarray(vertices), np.asarray(tris, np.int64), np.asarray(normals), np.asarray(uvs))


def sweep(
    bend_radius: float, arc: float, radii: Sequence[float], segments: int = 32, steps: int = 40
) -> Mesh:
    """A tube of varying circular cross-section swept along a circular arc in the x-z plane.

    The arc (``arc`` degrees of a circle of ``bend_radius``) is centred on the origin and bulges towards
    +x; ``radii`` are cross-section radii spaced evenly along it (linearly interpolated). With a constant
    radius and 360 degrees it is a torus; a partial arc is a handle; a tapering one is a banana.
    """
    radii_arr = np.asarray(radii, dtype=np.float64)
    if bend_radius <= 0 or arc <= 0 or radii_arr.size < 1 or (radii_arr <= 0).any():
        raise ShapeError("a sweep needs a positive bend_radius, arc and radii")
    s = np.linspace(0.0, 1.0, steps + 1)
    r = np.interp(s, np.linspace(0.0, 1.0, radii_arr.size), radii_arr)
    phi = math.radians(arc) * (s - 0.5)
    centre = np.stack([bend_radius * np.cos(phi), np.zeros_like(phi), bend_radius * np.sin(phi)], axis=1)
    outward = np.stack([np.cos(phi), np.zeros_like(phi), np.sin(phi)], axis=1)
    binormal = np.array([0.0, 1.0, 0.0])
    theta = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    ring = np.cos(theta)[None, :, None] * outward[:, None, :] + np.sin(theta)[None, :, None] * binormal
    vertices = centre[:, None, :] + r[:, None, None] * ring
    n_around = segments + 1
    uv = np.stack(np.broadcast_arrays(theta[None, :] / (2 * math.pi), s[:, None]), axis=-1)
    tris = []
    for i in range(steps):
        a = i * n_around + np.arange(segments)
        b = a + n_around
        tris.append(np.stack([a, b + 1, a + 1], axis=1))
        tris.append(np.stack([a, b, b + 1], axis=1))
    mesh = Mesh(vertices.reshape(-1, 3), np.concatenate(tris), ring.reshape(-1, 3), uv.reshape(-1, 2))
    if arc >= 359.9:
        return mesh
    return Mesh.concatenate(
        [mesh, _cap(centre[0], -_tangent(phi[0]), r[0]), _cap(centre[-1], _tangent(phi[-1]), r[-1])]
    )


def _tangent(phi: float) -> FloatArray:
    return np.array([-math.sin(phi), 0.0, math.cos(phi)])


def _cap(centre: FloatArray, normal: FloatArray, radius: float, segments: int = 16) -> Mesh:
    """A flat disc closing a tube end."""
    a = np.cross(normal, [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    theta = np.linspace(0.0, 2.0 * math.pi, segments, endpoint=False)
    rim = centre + radius * (np.cos(theta)[:, None] * a + np.sin(theta)[:, None] * b)
    vertices = np.concatenate([centre[None], rim])
    idx = np.arange(segments)
    tris = np.stack([np.zeros(segments, np.int64), 1 + idx, 1 + (idx + 1) % segments], axis=1)
    normals = np.broadcast_to(normal, vertices.shape).copy()
    uv = np.zeros((len(vertices), 2))
    return Mesh(vertices, tris, normals, uv)


def _num(spec: dict[str, Any], key: str) -> float:
    value = spec.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or value <= 0:
        raise ShapeError(f"shape {spec.get('shape')!r} needs a positive number {key!r}, got {value!r}")
    return float(value)


def _vec(spec: dict[str, Any], key: str, n: int) -> list[float]:
    value = spec.get(key)
    if not isinstance(value, list) or len(value) != n or not all(isinstance(x, int | float) for x in value):
        raise ShapeError(f"shape {spec.get('shape')!r} needs {key!r} as {n} numbers, got {value!r}")
    return [float(x) for x in value]


BUILDERS: dict[str, Callable[[dict[str, Any]], Mesh]] = {
    "box": lambda s: box(_vec(s, "size", 3)),
    "cylinder": lambda s: cylinder(_num(s, "radius"), _num(s, "height")),
    "cone": lambda s: cone(_num(s, "radius"), _num(s, "height"), float(s.get("top_radius", 0.0))),
    "sphere": lambda s: sphere(_num(s, "radius")),
    "ellipsoid": lambda s: ellipsoid(_vec(s, "radii", 3)),
    "capsule": lambda s: capsule(_num(s, "radius"), _num(s, "length")),
    "torus": lambda s: sweep(_num(s, "radius"), float(s.get("arc", 360.0)), [_num(s, "tube")]),
    "sweep": lambda s: sweep(_num(s, "bend_radius"), _num(s, "arc"), s.get("radii") or []),
    "lathe": lambda s: lathe(s.get("profile") or []),
}


def build(spec: dict[str, Any]) -> Mesh:
    """The mesh of one part definition (``shape`` plus its dimensions), in the part's frame."""
    shape = spec.get("shape")
    if shape not in BUILDERS:
        raise ShapeError(f"unknown shape {shape!r}; known: {', '.join(sorted(BUILDERS))}")
    try:
        return BUILDERS[str(shape)](spec)
    except (TypeError, ValueError) as exc:
        if isinstance(exc, ShapeError):
            raise
        raise ShapeError(f"shape {shape!r}: {exc}") from None
