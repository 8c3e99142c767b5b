"""The real Rasa backend: `rasa train nlu` into a temporary state directory, served on loopback.

Skipped, with the reason printed, only where Rasa's venv (Python 3.10) is absent.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from nlu import NLUConfig, corpus
from nlu.evaluation import score_backend
from nlu.rasa_backend import RasaBackend

if TYPE_CHECKING:
    from tests.conftest import TrainedRasa

pytestmark = [pytest.mark.rasa, pytest.mark.slow]


@pytest.fixture(scope="module")
def rasa(tmp_path_factory: pytest.TempPathFactory, trained_rasa: TrainedRasa) -> Iterator[RasaBackend]:
    """The session's trained model (tests/conftest.py: one `rasa train nlu` per run, skipped with the
    reason printed where Rasa's venv is absent), served from a state directory of this module."""
    state = tmp_path_factory.mktemp("state")
    shutil.copytree(trained_rasa.models, state / "nlu" / "rasa" / "models")
    with RasaBackend(NLUConfig(backend="rasa", state_dir=state)) as backend:  # 3 folds, as trained
        yield backend


def test_served_on_loopback_with_a_cached_calibrated_model(rasa: RasaBackend) -> None:
    assert rasa.server.url.startswith("http://127.0.0.1:")
    models = list(rasa.env.models_dir.glob("nlu-*.tar.gz"))
    assert len(models) == 1 and models[0] == rasa.server.model
    assert list(rasa.env.models_dir.glob("threshold-*.json"))
    assert 0.0 < rasa.threshold < 0.9


@pytest.mark.parametrize(
    ("text", "intent", "entity"),
    [
        ("what is this", "recognize", None),
        ("this is a soda can", "request_learn", "soda can"),
        ("No, it's laundry detergent", "reject", "laundry detergent"),
        ("forget the stapler", "forget", "stapler"),
        ("", "out_of_scope", None),
        ("thanks a lot", "thanks", None),
        ("forget everything you know", "forget_all", None),
        ("no, I said toaster", "reject", "toaster"),
        ("it is an orange", "request_learn", "orange"),
    ],
)
def test_parse(rasa: RasaBackend, text: str, intent: str, entity: str | None) -> None:
    result = rasa.parse(text)
    assert (result.intent, result.entity) == (intent, entity)


def test_quality_on_the_held_out_test_set(rasa: RasaBackend) -> None:
    report = score_backend(rasa, corpus.load(corpus.TEST_FILE))
    assert report.accuracy >= 0.95, report.errors
    assert report.entity_exact_match >= 0.95, report.errors


def test_state_stays_in_the_state_directory(rasa: RasaBackend) -> None:
    assert Path(rasa.env.environ()["HOME"]).is_relative_to(rasa.env.state_dir)
    assert rasa.env.environ()["RASA_TELEMETRY_ENABLED"] == "false"
