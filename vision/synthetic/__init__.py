"""The synthetic tabletop corpus: household objects on a table seen by a robot's head RGB-D camera.

Objects are defined in YAML (corpora/scenes/), built from primitives, ray cast with Open3D and shaded
here, with a structured-light sensor model on top. Every frame carries its ground truth in
``frame.metadata`` (see :func:`render_showing`). docs/CORPUS.md has the camera, sessions, noise model
and speed figures.

The names below are imported on first use, so reading the catalogue (``apprentice corpus list``)
does not pay for importing Open3D.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from vision.synthetic.catalog import Catalog, CatalogError, list_categories, load_catalog
    from vision.synthetic.scene import session_ids
    from vision.synthetic.sensor import SensorConfig
    from vision.synthetic.showing import ShowingConfig, iter_showing, render_showing

_EXPORTS = {
    "Catalog": "catalog",
    "CatalogError": "catalog",
    "list_categories": "catalog",
    "load_catalog": "catalog",
    "session_ids": "scene",
    "SensorConfig": "sensor",
    "ShowingConfig": "showing",
    "iter_showing": "showing",
    "render_showing": "showing",
}
__all__ = [
    "Catalog",
    "CatalogError",
    "SensorConfig",
    "ShowingConfig",
    "iter_showing",
    "list_categories",
    "load_catalog",
    "render_showing",
    "session_ids",
]


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
