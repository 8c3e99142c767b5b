"""Typed configuration of the NLU: which backend, where its data and state live, how it is tuned."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from nlu import corpus, spacy_model

REPO_ROOT = Path(__file__).resolve().parent.parent
RASA_ENV = "APPRENTICE_RASA"
BACKENDS = ("rasa", "builtin")


@dataclass(frozen=True)
class BuiltinConfig:
    """spaCy lemma + character n-gram features into a linear SVM with sigmoid-calibrated probabilities."""

    c: float = 1.0
    calibration_folds: int = 3  # CalibratedClassifierCV folds (probabilities for the ranking)
    threshold_folds: int = 5  # cross-validation folds the out-of-scope threshold is calibrated on
    seed: int = 0


@dataclass(frozen=True)
class RasaConfig:
    """Where Rasa lives and how its server is run. ``executable`` None: $APPRENTICE_RASA, then
    <repo>/.venv-rasa/bin/rasa."""

    executable: Path | None = None
    config_file: Path = corpus.RASA_CONFIG_FILE
    startup_timeout_s: float = 180.0
    train_timeout_s: float = 900.0
    request_timeout_s: float = 10.0
    max_restarts: int = 1
    threshold_folds: int = 3  # 0: no calibration run, use fallback_threshold
    fallback_threshold: float = 0.3

    def resolve_executable(self) -> Path:
        if self.executable is not None:
            return self.executable
        if os.environ.get(RASA_ENV):
            return Path(os.environ[RASA_ENV])
        return REPO_ROOT / ".venv-rasa" / "bin" / "rasa"


@dataclass(frozen=True)
class NLUConfig:
    """``state_dir`` holds trained models, caches and Rasa's HOME; None means <repo>/.state."""

    backend: str = "builtin"
    train_file: Path = corpus.TRAIN_FILE
    state_dir: Path | None = None
    threshold: float | None = None  # None: calibrated on cross-validation of the training data
    spacy_model: str = spacy_model.DEFAULT_MODEL
    builtin: BuiltinConfig = field(default_factory=BuiltinConfig)
    rasa: RasaConfig = field(default_factory=RasaConfig)

    def resolve_state_dir(self) -> Path:
        return (self.state_dir or REPO_ROOT / ".state") / "nlu"
