"""Where the service keeps its state (memory, trained NLU models, caches): ``.state/`` in the checkout,
or ``$APPRENTICE_STATE_DIR``."""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CORPORA = REPO / "corpora"


def state_dir() -> Path:
    path = Path(os.environ.get("APPRENTICE_STATE_DIR", REPO / ".state"))
    path.mkdir(parents=True, exist_ok=True)
    return path
