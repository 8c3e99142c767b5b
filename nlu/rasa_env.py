"""Where Rasa is and the environment it runs in: its own venv, its HOME inside our state directory."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from nlu.backend import NLUError
from nlu.config import RASA_ENV, RasaConfig

# Variables of our Python 3.11 environment that would leak into Rasa's Python 3.10.
_LEAKY = ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP")


class RasaUnavailable(NLUError):
    """Rasa cannot be used here; the message says why (the factory then falls back to builtin)."""


@dataclass(frozen=True)
class RasaEnv:
    executable: Path
    state_dir: Path  # <state>/nlu/rasa: home/, models/, work/, logs

    @property
    def python(self) -> Path:
        """The interpreter of Rasa's venv (rasa_folds.py runs in it)."""
        return self.executable.parent / "python"

    @property
    def models_dir(self) -> Path:
        return self.state_dir / "models"

    @property
    def work_dir(self) -> Path:
        """Rasa's working directory: empty, so it finds no stray endpoints.yml or credentials.yml."""
        return self.state_dir / "work"

    def environ(self) -> dict[str, str]:
        home = self.state_dir / "home"
        env = {k: v for k, v in os.environ.items() if k not in _LEAKY}
        env.update(
            HOME=str(home),
            XDG_CACHE_HOME=str(home / ".cache"),
            MPLCONFIGDIR=str(home / ".matplotlib"),
            RASA_CACHE_DIRECTORY=str(home / ".rasa" / "cache"),
            RASA_TELEMETRY_ENABLED="false",
            TF_CPP_MIN_LOG_LEVEL="3",
            PYTHONWARNINGS="ignore",
        )
        return env

    def prepare(self) -> None:
        for path in (self.state_dir / "home", self.models_dir, self.work_dir):
            path.mkdir(parents=True, exist_ok=True)


def locate(config: RasaConfig, state_dir: Path) -> RasaEnv:
    """The Rasa environment, or RasaUnavailable saying what is missing and how to get it."""
    exe = config.resolve_executable()
    if not exe.is_file() or not os.access(exe, os.X_OK):
        raise RasaUnavailable(
            f"no Rasa executable at {exe} (run `make setup` with Python 3.10 installed to create "
            f".venv-rasa, or point ${RASA_ENV} at a Rasa 3.6 `rasa` executable)"
        )
    env = RasaEnv(executable=exe, state_dir=state_dir / "rasa")
    if not env.python.is_file():
        raise RasaUnavailable(f"{exe} is not inside a virtual environment (no {env.python})")
    env.prepare()
    return env
