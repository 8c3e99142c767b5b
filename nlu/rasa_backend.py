"""The Rasa backend: intents from a Rasa Open Source 3.6 server, entities from our spaCy extractor.

Rasa runs in its own Python 3.10 venv, so it is driven over its HTTP API. If the server dies
mid-session, the next parse detects it, restarts it once and tells the owner through ``on_restart``
(the dialogue can then apologise for the pause); a second death raises NLUError.
"""

from __future__ import annotations

import logging
import urllib.error
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

from spacy.tokens import Doc

from nlu import rasa_training
from nlu.backend import NLUBackend, NLUError
from nlu.config import NLUConfig
from nlu.corpus import Example
from nlu.rasa_env import RasaUnavailable, locate
from nlu.rasa_server import RasaServer, ServerDied
from nlu.result import IntentScore

log = logging.getLogger(__name__)
RestartListener = Callable[[str], None]


class RasaBackend(NLUBackend):
    name = "rasa"

    def __init__(self, config: NLUConfig, on_restart: RestartListener | None = None) -> None:
        """Locate Rasa, train (or reuse) the model, calibrate the threshold and start the server.
        Raises RasaUnavailable with the reason when any step is impossible here."""
        rasa = config.rasa
        self.env = locate(rasa, config.resolve_state_dir())
        self.config = config
        self.on_restart = on_restart
        self.restarts = 0
        # Calibration trains its own fold models; it runs beside training and start-up, not after them.
        with ThreadPoolExecutor(max_workers=1) as pool:
            threshold = pool.submit(self._threshold)
            model = rasa_training.train(self.env, config.train_file, rasa.config_file, rasa.train_timeout_s)
            self.server = RasaServer(self.env, model, rasa.startup_timeout_s, rasa.request_timeout_s)
            self.server.start()
            try:
                super().__init__(threshold=threshold.result(), spacy_name=config.spacy_model)
            except BaseException:
                self.server.stop()
                raise

    def _threshold(self) -> float:
        config, rasa = self.config, self.config.rasa
        if config.threshold is not None:
            return config.threshold
        if rasa.threshold_folds < 2:
            return rasa.fallback_threshold
        try:
            return rasa_training.calibrated_threshold(
                self.env, config.train_file, rasa.config_file, rasa.threshold_folds, rasa.train_timeout_s
            )
        except RasaUnavailable as exc:  # the served model is still good: keep it, with the fixed threshold
            log.warning("Rasa threshold calibration failed, using %.2f: %s", rasa.fallback_threshold, exc)
            return rasa.fallback_threshold

    def rank(self, texts: Sequence[str], docs: Sequence[Doc]) -> list[list[IntentScore]]:
        return [self._rank_one(text) for text in texts]

    def cross_validate(self, examples: Sequence[Example], folds: int) -> list[list[IntentScore]]:
        rasa = self.config.rasa
        return rasa_training.cross_validate(self.env, examples, rasa.config_file, folds, rasa.train_timeout_s)

    def close(self) -> None:
        self.server.stop()

    def _rank_one(self, text: str) -> list[IntentScore]:
        try:
            answer = self._parse_with_restart(text)
        except urllib.error.HTTPError as exc:
            log.warning("Rasa rejected %r with HTTP %d; treating it as out of scope", text[:80], exc.code)
            return []
        ranking = answer.get("intent_ranking") or [answer.get("intent") or {}]
        return [IntentScore(str(r["name"]), float(r["confidence"])) for r in ranking if r.get("name")]

    def _parse_with_restart(self, text: str) -> dict[str, Any]:
        try:
            return self.server.parse(text)
        except ServerDied as exc:
            if self.restarts >= self.config.rasa.max_restarts:
                raise NLUError(f"Rasa server died again and was not restarted: {exc}") from exc
            self.restarts += 1
            message = f"Rasa server died ({exc}); restarting it (restart {self.restarts})"
            log.warning(message)
            if self.on_restart is not None:
                self.on_restart(message)
            self.server.start()
            try:
                return self.server.parse(text)
            except ServerDied as again:
                raise NLUError(f"Rasa server died right after its restart: {again}") from again
