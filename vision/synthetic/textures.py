"""Procedural surface textures painted in a part's (u, v) coordinates.

A part's albedo is its base colour with texture layers applied in order. Each layer is a mapping from
the category YAML with a ``pattern`` and its parameters (colours already resolved to RGB in [0, 1]):

``stripes``  ``axis`` u|v, ``count``, ``width`` (fraction of a period), ``color``
``band``     a label: ``v0``..``v1`` (and ``u0``..``u1``) painted ``color``; ``print: true`` adds rows of
             text-like marks in ``color2``
``checker``  ``count_u``, ``count_v``, ``color``
``spots``    ``count`` (cells across u), ``size`` (0..1), ``color``
``gradient`` blend towards ``color`` from ``v0`` to ``v1``
``noise``    multiplicative brightness ``amount`` at ``scale`` cells (peel, cardboard, wood)

Patterns are deterministic functions of (u, v) and the layer's ``seed``, so an instance looks the same
in every frame and session, and moves with the object.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


class TextureError(ValueError):
    """A texture layer names an unknown pattern or has unusable parameters."""


def _hash(i: npt.NDArray[np.int64], j: npt.NDArray[np.int64], seed: int) -> Array:
    """A uniform [0, 1) value per integer lattice point (a 32-bit integer hash, vectorised)."""
    h = (i.astype(np.uint64) * np.uint64(73856093)) ^ (j.astype(np.uint64) * np.uint64(19349663))
    h ^= np.uint64(seed * 83492791 & 0xFFFFFFFF)
    h = (h ^ (h >> np.uint64(13))) * np.uint64(0x5BD1E995)
    h ^= h >> np.uint64(15)
    return (h & np.uint64(0xFFFFFF)).astype(np.float64) / float(0x1000000)


def value_noise(u: Array, v: Array, scale: float, seed: int) -> Array:
    """Smooth noise in [0, 1): bilinear interpolation of lattice hashes with a smoothstep fade."""
    x, y = u * scale, v * scale
    i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = x - i, y - j
    fx, fy = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy)
    a, b = _hash(i, j, seed), _hash(i + 1, j, seed)
    c, d = _hash(i, j + 1, seed), _hash(i + 1, j + 1, seed)
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy


def _color(layer: dict[str, Any], key: str = "color") -> Array:
    value = layer.get(key)
    if value is None:
        raise TextureError(f"texture {layer.get('pattern')!r} needs {key!r}")
    return np.asarray(value, dtype=np.float64)


def _paint(albedo: Array, where: npt.NDArray[np.bool_], color: Array) -> None:
    albedo[where] = color


def _stripes(albedo: Array, u: Array, v: Array, layer: dict[str, Any]) -> None:
    t = u if layer.get("axis", "v") == "u" else v
    phase = (t * float(layer.get("count", 4)) + float(layer.get("phase", 0.0))) % 1.0
    _paint(albedo, phase < float(layer.get("width", 0.5)), _color(layer))


def _band(albedo: Array, u: Array, v: Array, layer: dict[str, Any]) -> None:
    v0, v1 = float(layer.get("v0", 0.3)), float(layer.get("v1", 0.7))
    u0, u1 = float(layer.get("u0", 0.0)), float(layer.get("u1", 1.0))
    inside = (v >= v0) & (v <= v1) & (u >= u0) & (u <= u1)
    _paint(albedo, inside, _color(layer))
    if layer.get("print"):
        s = (u - u0) / max(u1 - u0, 1e-6)
        t = (v - v0) / max(v1 - v0, 1e-6)
        rows = int(layer.get("rows", 3))
        line = np.floor(t * (rows * 2 + 1)).astype(np.int64)
        on_line = (line % 2 == 1) & inside
        char = np.floor(s * float(layer.get("chars", 24))).astype(np.int64)
        within = (s * float(layer.get("chars", 24))) % 1.0 < 0.75
        letter = _hash(char, line, int(layer.get("seed", 7))) < 0.7
        _paint(albedo, on_line & within & letter, _color(layer, "color2"))


def _checker(albedo: Array, u: Array, v: Array, layer: dict[str, Any]) -> None:
    cu = np.floor(u * float(layer.get("count_u", 8))).astype(np.int64)
    cv = np.floor(v * float(layer.get("count_v", 8))).astype(np.int64)
    _paint(albedo, (cu + cv) % 2 == 0, _color(layer))


def _spots(albedo: Array, u: Array, v: Array, layer: dict[str, Any]) -> None:
    n = float(layer.get("count", 12))
    seed = int(layer.get("seed", 3))
    x, y = u * n, v * n
    i, j = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    cx, cy = i + 0.2 + 0.6 * _hash(i, j, seed), j + 0.2 + 0.6 * _hash(i, j, seed + 1)
    present = _hash(i, j, seed + 2) < float(layer.get("density", 0.5))
    radius = float(layer.get("size", 0.25))
    _paint(albedo, present & ((x - cx) ** 2 + (y - cy) ** 2 < radius**2), _color(layer))


def _gradient(albedo: Array, u: Array, v: Array, layer: dict[str, Any]) -> None:
    v0, v1 = float(layer.get("v0", 0.0)), float(layer.get("v1", 1.0))
    w = np.clip((v - v0) / (v1 - v0 if v1 != v0 else 1e-6), 0.0, 1.0)[:, None]
    albedo[:] = albedo * (1 - w) + _color(layer) * w


def _noise(albedo: Array, u: Array, v: Array, layer: dict[str, Any]) -> None:
    scale = float(layer.get("scale", 20.0))
    n = value_noise(u, v, scale, int(layer.get("seed", 1)))
    n = 0.6 * n + 0.4 * value_noise(u, v, scale * 3.1, int(layer.get("seed", 1)) + 11)
    albedo *= (1.0 + float(layer.get("amount", 0.2)) * (2.0 * n - 1.0))[:, None]


PATTERNS: dict[str, Callable[[Array, Array, Array, dict[str, Any]], None]] = {
    "stripes": _stripes,
    "band": _band,
    "checker": _checker,
    "spots": _spots,
    "gradient": _gradient,
    "noise": _noise,
}


def albedo(base: Array, uv: Array, layers: list[dict[str, Any]]) -> Array:
    """sRGB albedo (N, 3) in [0, 1] of N surface points with texture coordinates ``uv`` (N, 2)."""
    out = np.tile(np.asarray(base, dtype=np.float64), (len(uv), 1))
    u, v = uv[:, 0], uv[:, 1]
    for layer in layers:
        pattern = layer.get("pattern")
        if pattern not in PATTERNS:
            raise TextureError(f"unknown texture pattern {pattern!r}; known: {', '.join(sorted(PATTERNS))}")
        PATTERNS[str(pattern)](out, u, v, layer)
    return np.clip(out, 0.0, 1.0)
