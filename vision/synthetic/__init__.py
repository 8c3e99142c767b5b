"""The synthetic tabletop corpus: household objects on a table seen by a robot's head RGB-D camera.

Objects are defined in YAML (corpora/scenes/), built from primitives, ray cast with Open3D and shaded
here, with a structured-light sensor model on top. Every frame carries its ground truth in
``frame.metadata`` (see :func:`render_showing`). docs/CORPUS.md has the camera, sessions, noise model
and speed figures.
"""

from vision.synthetic.catalog import Catalog, CatalogError, list_categories, load_catalog
from vision.synthetic.scene import session_ids
from vision.synthetic.sensor import SensorConfig
from vision.synthetic.showing import ShowingConfig, iter_showing, render_showing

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
