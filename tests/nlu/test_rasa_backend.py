"""RasaBackend's process management against a fake `rasa` executable (tests/nlu/fake_rasa.py)."""

from __future__ import annotations

import logging
import os
import signal
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from nlu import NLUConfig, NLUError, RasaConfig, create_backend
from nlu.builtin import BuiltinBackend
from nlu.rasa_backend import RasaBackend

FAKE = Path(__file__).with_name("fake_rasa.py")


@pytest.fixture
def fake_rasa(tmp_path: Path) -> Path:
    """A venv-shaped bin/ with a `rasa` script and a `python`, as RasaEnv expects."""
    bin_dir = tmp_path / "venv" / "bin"
    bin_dir.mkdir(parents=True)
    exe = bin_dir / "rasa"
    exe.write_text(
        f"#!{sys.executable}\nimport runpy, sys\nrunpy.run_path({str(FAKE)!r}, run_name='__main__')\n"
    )
    exe.chmod(0o755)
    (bin_dir / "python").symlink_to(sys.executable)
    return exe


def _config(exe: Path, state: Path) -> NLUConfig:
    rasa = RasaConfig(executable=exe, threshold_folds=0, fallback_threshold=0.5, startup_timeout_s=30)
    return NLUConfig(backend="rasa", state_dir=state, rasa=rasa)


def _kill(backend: RasaBackend) -> None:
    assert backend.server.process is not None
    os.killpg(backend.server.process.pid, signal.SIGKILL)
    backend.server.process.wait()


def test_trains_once_serves_parses_and_stops(fake_rasa: Path, tmp_path: Path) -> None:
    state = tmp_path / "state"
    for _ in range(2):
        with RasaBackend(_config(fake_rasa, state)) as backend:
            result = backend.parse("this is a box of cookies")
            assert (result.intent, result.entity) == ("request_learn", "box of cookies")
            assert backend.parse("hello there").intent == "greet"
            process = backend.server.process
            assert process is not None and process.poll() is None
        assert process.poll() is not None  # stopped with the backend
    home = state / "nlu" / "rasa" / "home"
    assert len((home / "trainings.log").read_text().splitlines()) == 1  # second start used the cache
    assert (home / "telemetry.env").read_text() == "false"


def test_a_dead_server_is_restarted_once_and_the_owner_told(fake_rasa: Path, tmp_path: Path) -> None:
    told: list[str] = []
    with RasaBackend(_config(fake_rasa, tmp_path), on_restart=told.append) as backend:
        _kill(backend)
        assert backend.parse("hello").intent == "greet"
        assert backend.restarts == 1 and len(told) == 1
        _kill(backend)
        with pytest.raises(NLUError):
            backend.parse("hello")


def test_an_http_error_is_out_of_scope_not_a_crash(fake_rasa: Path, tmp_path: Path) -> None:
    with RasaBackend(_config(fake_rasa, tmp_path)) as backend:
        assert backend.parse("a bad request").intent == "out_of_scope"
        assert backend.restarts == 0


def test_missing_rasa_falls_back_to_builtin_with_one_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture, monkeypatch: pytest.MonkeyPatch, builtin: BuiltinBackend
) -> None:
    monkeypatch.setattr("nlu.factory.BuiltinBackend", lambda *args, **kwargs: builtin)  # skip retraining
    with caplog.at_level(logging.WARNING):
        backend = create_backend(_config(tmp_path / "no" / "rasa", tmp_path))
    assert isinstance(backend, BuiltinBackend)
    warnings = [r for r in caplog.records if r.levelno >= logging.WARNING]
    assert len(warnings) == 1 and "no Rasa executable" in warnings[0].getMessage()


def test_unknown_backend_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="unknown NLU backend"):
        create_backend(NLUConfig(backend="dialogflow"))


def test_a_failed_calibration_keeps_rasa_with_the_fixed_threshold(fake_rasa: Path, tmp_path: Path) -> None:
    config = _config(fake_rasa, tmp_path)
    config = replace(config, rasa=replace(config.rasa, threshold_folds=2))  # the fake cannot run folds
    with RasaBackend(config) as backend:
        assert backend.threshold == 0.5
        assert backend.parse("hello").intent == "greet"
