"""The object catalogue: categories, instances, colours and materials, read from YAML in corpora/scenes/.

Adding a category is adding one YAML file (``main/`` for the categories the robot is taught and
evaluated on, ``base/`` for the disjoint set that only trains the feature backbone); no code changes.
A category file lists named ``parts`` (a primitive from :mod:`vision.synthetic.shapes` with its
dimensions, ``position`` [m], ``rotation`` [deg, xyz], ``color``, ``material`` and ``texture`` layers)
and ``instances`` that each override what makes them differ: ``scale`` [sx, sy, sz], ``colors`` (slot ->
colour), ``parts`` (per-part field overrides) and ``textures`` (per-part layer lists). Colours are names
from ``palette.yaml`` shared by every category, so no colour belongs to one category alone.

The object frame has z up and its origin on the table at the centre of the footprint: a part resting
on the table has its lowest point at z = 0.
"""

from __future__ import annotations

import copy
import logging
import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from vision.synthetic.shapes import Mesh, ShapeError, build
from vision.synthetic.textures import PATTERNS

log = logging.getLogger(__name__)

DEFAULT_DIR = Path(__file__).resolve().parents[2] / "corpora" / "scenes"
SCENES_ENV = "APPRENTICE_SCENES"
RGB = tuple[float, float, float]


class CatalogError(ValueError):
    """A scene definition file is missing or malformed; the message names the file and the problem."""


@dataclass(frozen=True)
class Material:
    """How a surface reflects light and how the depth sensor copes with it.

    ``specular``/``shininess`` are Blinn-Phong terms; ``ir_dropout`` is the probability that the
    depth camera loses a pixel of this surface (glass, chrome); ``glare_dropout`` loses pixels where
    the specular highlight is strong (saturated infrared pattern on shiny plastic or metal).
    """

    specular: float = 0.05
    shininess: float = 8.0
    ir_dropout: float = 0.0
    glare_dropout: float = 0.0


@dataclass
class PartDef:
    name: str
    spec: dict[str, Any]
    position: tuple[float, float, float]
    rotation: tuple[float, float, float]
    color: RGB
    material: Material
    texture: list[dict[str, Any]]


@dataclass
class InstanceDef:
    category: str
    id: int
    parts: list[PartDef]
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    source: str = ""
    _mesh_cache: list[Mesh] = field(default_factory=list, repr=False)

    def meshes(self) -> list[Mesh]:
        """One mesh per part in the object frame (scaled, placed, resting on z = 0), built once."""
        if not self._mesh_cache:
            raw = []
            for part in self.parts:
                try:
                    mesh = build(part.spec)
                except ShapeError as exc:
                    raise CatalogError(
                        f"{self.source}: instance {self.id} part {part.name!r}: {exc}"
                    ) from None
                raw.append(mesh.transformed(_placement(part.position, part.rotation)))
            lowest = min(m.vertices[:, 2].min() for m in raw)
            centre = np.concatenate([m.vertices for m in raw]).mean(axis=0)
            shift = np.eye(4)
            shift[:3, 3] = (-centre[0], -centre[1], -lowest)
            scale = np.diag([*self.scale, 1.0])
            self._mesh_cache.extend(m.transformed(scale @ shift) for m in raw)
        return self._mesh_cache

    def extent(self) -> np.ndarray:
        """Axis-aligned bounding box (2, 3) of the instance in its own frame."""
        pts = np.concatenate([m.vertices for m in self.meshes()])
        return np.stack([pts.min(axis=0), pts.max(axis=0)])


@dataclass
class CategoryDef:
    id: str
    description: str
    base: bool
    instances: list[InstanceDef]
    source: str = ""

    def instance(self, instance_id: int) -> InstanceDef:
        for inst in self.instances:
            if inst.id == instance_id:
                return inst
        known = ", ".join(str(i.id) for i in self.instances)
        raise CatalogError(f"category {self.id!r} has no instance {instance_id} (instances: {known})")


@dataclass
class Catalog:
    """Every category (main and base), the shared palette and materials, and the session definitions."""

    root: Path
    categories: dict[str, CategoryDef]
    palette: dict[str, RGB]
    materials: dict[str, Material]
    sessions: dict[str, Any]

    def category(self, category_id: str) -> CategoryDef:
        if category_id not in self.categories:
            raise CatalogError(f"unknown category {category_id!r} (see `apprentice corpus list`)")
        return self.categories[category_id]

    def ids(self, base: bool = False) -> list[str]:
        return sorted(c.id for c in self.categories.values() if c.base == base)


def _placement(position: tuple[float, float, float], rotation: tuple[float, float, float]) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    m = np.eye(4)
    m[:3, :3] = Rotation.from_euler("xyz", rotation, degrees=True).as_matrix()
    m[:3, 3] = position
    return m


def scenes_dir(base_dir: str | Path | None = None) -> Path:
    """Where the definitions live: the argument, else $APPRENTICE_SCENES, else the repo's corpora/scenes."""
    return Path(base_dir or os.environ.get(SCENES_ENV) or DEFAULT_DIR)


def load_catalog(base_dir: str | Path | None = None) -> Catalog:
    """Read and validate every definition (cached per directory: the files are read once)."""
    return _load(scenes_dir(base_dir).resolve())


@lru_cache(maxsize=4)
def _load(root: Path) -> Catalog:
    palette = {
        k: _rgb(v, root / "palette.yaml", k) for k, v in _read(root / "palette.yaml", "colors").items()
    }
    materials = {}
    for name, props in _read(root / "materials.yaml", "materials").items():
        try:
            materials[name] = Material(**props)
        except TypeError as exc:
            raise CatalogError(f"{root / 'materials.yaml'}: material {name!r}: {exc}") from None
    sessions = _read(root / "sessions.yaml", "sessions")
    categories: dict[str, CategoryDef] = {}
    for folder, base in (("main", False), ("base", True)):
        for path in sorted((root / folder).glob("*.yaml")):
            cat = _category(path, base, palette, materials)
            if cat.id in categories:
                raise CatalogError(
                    f"{path}: category {cat.id!r} is also defined in {categories[cat.id].source}"
                )
            categories[cat.id] = cat
    if not categories:
        raise CatalogError(f"{root}: no category definitions in main/ or base/")
    return Catalog(root, categories, palette, materials, sessions)


def _read(path: Path, key: str) -> dict[str, Any]:
    doc = _yaml(path)
    if not isinstance(doc.get(key), dict):
        raise CatalogError(f"{path}: expected a mapping under {key!r}")
    return dict(doc[key])


def _yaml(path: Path) -> dict[str, Any]:
    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise CatalogError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise CatalogError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(doc, dict):
        raise CatalogError(f"{path}: expected a YAML mapping at the top level")
    return doc


def _rgb(value: Any, path: Path, what: str) -> RGB:
    if (
        isinstance(value, list)
        and len(value) == 3
        and all(isinstance(c, int | float) and 0 <= c <= 255 for c in value)
    ):
        return (value[0] / 255.0, value[1] / 255.0, value[2] / 255.0)
    raise CatalogError(f"{path}: {what}: a colour is a palette name or [r, g, b] in 0..255, got {value!r}")


def _category(path: Path, base: bool, palette: dict[str, RGB], materials: dict[str, Material]) -> CategoryDef:
    doc = _yaml(path)
    cat_id = doc.get("id", path.stem)
    if cat_id != path.stem or not str(cat_id).replace("_", "").isalnum() or not str(cat_id).islower():
        raise CatalogError(f"{path}: id {cat_id!r} must equal the file name and be lower_snake_case")
    parts, instances = doc.get("parts"), doc.get("instances")
    if not isinstance(parts, dict) or not parts:
        raise CatalogError(f"{path}: 'parts' must map part names to definitions")
    if not isinstance(instances, list) or not instances:
        raise CatalogError(f"{path}: 'instances' must be a non-empty list")
    defaults = doc.get("colors") or {}
    built = [
        _instance(path, cat_id, i + 1, inst, parts, defaults, palette, materials)
        for i, inst in enumerate(instances)
    ]
    return CategoryDef(cat_id, str(doc.get("description", "")), base, built, str(path))


def _instance(
    path: Path,
    cat_id: str,
    number: int,
    inst: Any,
    parts: dict[str, Any],
    defaults: dict[str, Any],
    palette: dict[str, RGB],
    materials: dict[str, Material],
) -> InstanceDef:
    if not isinstance(inst, dict):
        raise CatalogError(f"{path}: instance {number} must be a mapping")
    where = f"{path}: instance {number}"
    slots = {**defaults, **(inst.get("colors") or {})}
    overrides = inst.get("parts") or {}
    textures = inst.get("textures") or {}
    unknown = (set(overrides) | set(textures)) - set(parts)
    if unknown:
        raise CatalogError(f"{where}: overrides unknown parts {sorted(unknown)}")
    built = []
    for name, base_spec in parts.items():
        override = overrides.get(name) or {}
        if not isinstance(base_spec, dict) or not isinstance(override, dict):
            raise CatalogError(f"{where} part {name!r}: a part and its override must be mappings")
        spec = {**copy.deepcopy(base_spec), **override}
        if spec.pop("omit", False):
            continue
        layers = textures.get(name, spec.pop("texture", []))
        spec.pop("texture", None)
        built.append(_part(f"{where} part {name!r}", name, spec, layers, slots, palette, materials))
    scale = inst.get("scale", [1.0, 1.0, 1.0])
    if isinstance(scale, int | float):
        scale = [scale] * 3
    if (
        not isinstance(scale, list)
        or len(scale) != 3
        or not all(isinstance(s, int | float) and s > 0 for s in scale)
    ):
        raise CatalogError(f"{where}: scale must be a positive number or 3 positive numbers")
    return InstanceDef(cat_id, number, built, (float(scale[0]), float(scale[1]), float(scale[2])), str(path))


def _part(
    where: str,
    name: str,
    spec: dict[str, Any],
    layers: Any,
    slots: dict[str, Any],
    palette: dict[str, RGB],
    materials: dict[str, Material],
) -> PartDef:
    """One part of an instance: colours resolved, textures and material checked."""
    color = resolve_color(spec.pop("color", "white"), slots, palette, where)
    layers = [layers] if isinstance(layers, dict) else layers
    if not isinstance(layers, list) or not all(isinstance(x, dict) for x in layers):
        raise CatalogError(f"{where}: texture must be a layer mapping or a list of them")
    for layer in layers:
        if layer.get("pattern") not in PATTERNS:
            known = ", ".join(sorted(PATTERNS))
            raise CatalogError(f"{where}: unknown texture pattern {layer.get('pattern')!r} (known: {known})")
    resolved = [
        {
            k: (resolve_color(v, slots, palette, where) if k.startswith("color") else v)
            for k, v in layer.items()
        }
        for layer in layers
    ]
    material_name = spec.pop("material", "plastic")
    if material_name not in materials:
        raise CatalogError(f"{where}: unknown material {material_name!r}")
    position = _triple(spec.pop("position", [0.0, 0.0, 0.0]), f"{where} position")
    rotation = _triple(spec.pop("rotation", [0.0, 0.0, 0.0]), f"{where} rotation")
    return PartDef(name, spec, position, rotation, color, materials[material_name], resolved)


def _triple(value: Any, where: str) -> tuple[float, float, float]:
    numbers = isinstance(value, list | tuple) and all(isinstance(x, int | float) for x in value)
    if not numbers or len(value) != 3:
        raise CatalogError(f"{where}: expected 3 numbers, got {value!r}")
    return (float(value[0]), float(value[1]), float(value[2]))


def resolve_color(value: Any, slots: dict[str, Any], palette: dict[str, RGB], where: str) -> RGB:
    """A colour given as a slot name, a palette name or [r, g, b]."""
    seen = 0
    while isinstance(value, str) and value in slots and seen < 4:
        value, seen = slots[value], seen + 1
    if isinstance(value, str):
        if value not in palette:
            raise CatalogError(f"{where}: unknown colour {value!r} (not a slot nor in palette.yaml)")
        return palette[value]
    return _rgb(value, Path(where), "colour")


def list_categories(base: bool = False, base_dir: str | Path | None = None) -> list[str]:
    """Category ids of the main set (default) or of the backbone-training base set."""
    return load_catalog(base_dir).ids(base=base)
