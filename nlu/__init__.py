"""Natural-language understanding for apprentice: intents (Rasa or builtin spaCy + SVM) and open-set
object names from spaCy's dependency parse (Part et al., Sec. III-B). Start with ``create_backend``.

The names below are imported on first use (PEP 562): ``nlu.labels`` (the memory node, every CLI verb
that opens a memory) must not cost the ~5 s CPU of importing spaCy, thinc, torch and scikit-learn.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from nlu.backend import NLUBackend, NLUError
    from nlu.config import BuiltinConfig, NLUConfig, RasaConfig
    from nlu.factory import create_backend
    from nlu.labels import MAX_LABEL_CHARS, canonical_label
    from nlu.rasa_env import RasaUnavailable
    from nlu.result import ENTITY_INTENTS, INTENTS, OUT_OF_SCOPE, IntentScore, ParseResult

_MODULE_OF = {
    "ENTITY_INTENTS": "nlu.result",
    "INTENTS": "nlu.result",
    "MAX_LABEL_CHARS": "nlu.labels",
    "OUT_OF_SCOPE": "nlu.result",
    "BuiltinConfig": "nlu.config",
    "IntentScore": "nlu.result",
    "NLUBackend": "nlu.backend",
    "NLUConfig": "nlu.config",
    "NLUError": "nlu.backend",
    "ParseResult": "nlu.result",
    "RasaConfig": "nlu.config",
    "RasaUnavailable": "nlu.rasa_env",
    "canonical_label": "nlu.labels",
    "create_backend": "nlu.factory",
}
__all__ = [
    "ENTITY_INTENTS",
    "INTENTS",
    "MAX_LABEL_CHARS",
    "OUT_OF_SCOPE",
    "BuiltinConfig",
    "IntentScore",
    "NLUBackend",
    "NLUConfig",
    "NLUError",
    "ParseResult",
    "RasaConfig",
    "RasaUnavailable",
    "canonical_label",
    "create_backend",
]


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module 'nlu' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
