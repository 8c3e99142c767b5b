"""Where the service keeps its state: ``$APPRENTICE_STATE_DIR``, else ``.state/`` in the checkout.

Every verb takes its defaults from here, so one variable moves all of it: the perceptual memory
(``memory.sqlite``), the trained NLU models and Rasa's HOME (``nlu/``) and evaluation results
(``eval/``). The demo is the exception by design: it keeps its memory beside its summary, in its
``--out`` folder (``demo-output/``).
"""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CORPORA = REPO / "corpora"
STATE_ENV = "APPRENTICE_STATE_DIR"


def state_dir() -> Path:
    """The state folder (created when missing)."""
    path = Path(os.environ.get(STATE_ENV) or REPO / ".state")
    path.mkdir(parents=True, exist_ok=True)
    return path


def memory_path() -> Path:
    """The default perceptual memory file."""
    return state_dir() / "memory.sqlite"


def eval_dir() -> Path:
    """Where ``apprentice eval`` writes its JSON and plots by default."""
    return state_dir() / "eval"
