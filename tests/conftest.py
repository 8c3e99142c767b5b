"""Shared fixtures: the repository root, the shared data folder, free loopback ports, and one real
Rasa model per test session."""

from __future__ import annotations

import shutil
import socket
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture
def repo_root() -> Path:
    return REPO


@pytest.fixture
def pcl_dir() -> Path:
    """The real PCL captures in ../shared/data/pcl, or a skip with the reason."""
    path = SHARED_DATA / "pcl"
    if not path.is_dir():
        pytest.skip(f"real captures not found at {path} (a user's clone has no ../shared)")
    return path


@pytest.fixture
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass(frozen=True)
class TrainedRasa:
    """A real Rasa executable and a models folder holding what a service trains on its first start:
    the model of the shipped data and pipeline, and its out-of-scope threshold calibrated with the
    default number of folds. Copy ``models`` to ``<state>/nlu/rasa/models`` and the service starts
    its server at once; never write into it (it is shared by the whole session)."""

    executable: Path
    models: Path
    model: Path
    threshold: float


def rasa_or_skip() -> Path:
    """The real `rasa` executable, or a skip with the reason printed where its venv is absent."""
    from nlu import RasaConfig

    exe = RasaConfig().resolve_executable()
    if not exe.is_file():
        reason = f"Rasa venv absent: no {exe} (make setup creates it when Python 3.10 is installed)"
        print(reason)
        pytest.skip(reason)
    return exe


@pytest.fixture(scope="session")
def trained_rasa(tmp_path_factory: pytest.TempPathFactory) -> TrainedRasa:
    """One real `rasa train nlu` (and its threshold calibration, run beside it, as the backend does)
    per test session, with the defaults of the service. Reused from the checkout's .state when it
    already holds the model and threshold of exactly these inputs (the cache key is the same)."""
    from nlu import NLUConfig, rasa_training
    from nlu.rasa_env import locate

    rasa_or_skip()
    config = NLUConfig(backend="rasa", state_dir=tmp_path_factory.mktemp("trained-rasa"))
    rasa = config.rasa
    env = locate(rasa, config.resolve_state_dir())
    key = rasa_training.model_key(env, config.train_file, rasa.config_file)
    cached = REPO / ".state" / "nlu" / "rasa" / "models"
    for name in (f"nlu-{key}.tar.gz", f"threshold-{key}-{rasa.threshold_folds}.json"):
        if (cached / name).is_file():
            shutil.copy2(cached / name, env.models_dir / name)
    with ThreadPoolExecutor(max_workers=1) as pool:
        threshold = pool.submit(
            rasa_training.calibrated_threshold,
            env, config.train_file, rasa.config_file, rasa.threshold_folds, rasa.train_timeout_s,
        )  # fmt: skip
        model = rasa_training.train(env, config.train_file, rasa.config_file, rasa.train_timeout_s)
        return TrainedRasa(env.executable, env.models_dir, model, threshold.result())
