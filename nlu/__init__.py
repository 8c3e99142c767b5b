"""Natural-language understanding for apprentice: intents (Rasa or builtin spaCy + SVM) and open-set
object names from spaCy's dependency parse (Part et al., Sec. III-B). Start with ``create_backend``."""

from nlu.backend import NLUBackend, NLUError
from nlu.config import BuiltinConfig, NLUConfig, RasaConfig
from nlu.factory import create_backend
from nlu.labels import MAX_LABEL_CHARS, canonical_label
from nlu.rasa_env import RasaUnavailable
from nlu.result import ENTITY_INTENTS, INTENTS, OUT_OF_SCOPE, IntentScore, ParseResult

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
