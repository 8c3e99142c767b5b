"""Choosing the backend by config: Rasa when asked for and possible, else builtin with one warning."""

from __future__ import annotations

import logging

from nlu import corpus
from nlu.backend import NLUBackend
from nlu.builtin import BuiltinBackend
from nlu.config import BACKENDS, NLUConfig
from nlu.rasa_backend import RestartListener
from nlu.rasa_env import RasaUnavailable

log = logging.getLogger(__name__)


def create_backend(config: NLUConfig | None = None, on_restart: RestartListener | None = None) -> NLUBackend:
    """A trained, ready backend. ``backend="rasa"`` falls back to builtin, saying why, when Rasa is
    unavailable; ``on_restart`` hears about Rasa server restarts."""
    config = config or NLUConfig()
    if config.backend not in BACKENDS:
        raise ValueError(f"unknown NLU backend {config.backend!r}; choose one of {', '.join(BACKENDS)}")
    if config.backend == "rasa":
        from nlu.rasa_backend import RasaBackend

        try:
            return RasaBackend(config, on_restart=on_restart)
        except RasaUnavailable as exc:
            log.warning("Rasa NLU backend unavailable, using the builtin backend instead: %s", exc)
    return BuiltinBackend(
        corpus.load(config.train_file),
        config.builtin,
        threshold=config.threshold,
        spacy_name=config.spacy_model,
    )
