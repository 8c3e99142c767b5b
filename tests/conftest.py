"""Shared fixtures: the repository root, the shared data folder, free loopback ports, one real Rasa
model per test session, and one trained builtin NLU per session for the in-process NLU nodes."""

from __future__ import annotations

import shutil
import socket
import sys
from collections.abc import Iterator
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


_BUILTIN_CACHE: dict[tuple[object, ...], object] = {}


def shared_builtin(examples, config=None, threshold=None, spacy_name=None):  # type: ignore[no-untyped-def]
    """``BuiltinBackend(...)`` trained once per session for each distinct set of inputs. Training is
    deterministic (seeded SVM and folds) and a backend is never changed after it (close() releases
    nothing), so every NLU node of the session may share one: each in-process node would otherwise
    spend ~5 s CPU on spaCy over the corpus and the 5-fold threshold calibration."""
    from nlu.builtin import BuiltinBackend
    from nlu.spacy_model import DEFAULT_MODEL

    spacy_name = spacy_name or DEFAULT_MODEL
    key = (tuple(examples), config, threshold, spacy_name)
    if key not in _BUILTIN_CACHE:
        _BUILTIN_CACHE[key] = BuiltinBackend(examples, config, threshold=threshold, spacy_name=spacy_name)
    return _BUILTIN_CACHE[key]


@pytest.fixture(scope="session")
def builtin_nlu() -> object:
    """The session's builtin backend on the shipped training data (the one NLU nodes get)."""
    from nlu import corpus

    return shared_builtin(corpus.load(corpus.TRAIN_FILE))


@pytest.fixture(scope="session", autouse=True)
def _one_builtin_nlu_per_session() -> Iterator[None]:
    """``nlu.create_backend`` (every in-process NLU node) shares the session's trained builtin
    backends. Only where a collected test module already imported the factory: a run that never
    builds an NLU pays no spaCy import for it. Training itself is tested on BuiltinBackend directly."""
    factory = sys.modules.get("nlu.factory")
    if factory is None:
        yield
        return
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(factory, "BuiltinBackend", shared_builtin)
        yield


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
