"""Where Rasa is and the environment it runs in: its own venv, its HOME inside our state directory.

Every Rasa process (training, calibration folds, the server) is started by :meth:`RasaEnv.spawn`
and dies with us: it gets the parent-death signal (``PR_SET_PDEATHSIG``, SIGKILL), so even a
``kill -9`` of the service leaves no ``rasa`` behind, and it runs in its own process group, which
:func:`stop` ends whole. Rasa forks no workers of its own (checked with ``ps``), so the group holds
the one process. The parent-death signal fires when the *thread* that forked the child ends, so all
children are forked by one thread that lives as long as the process, never by a passing worker.
"""

from __future__ import annotations

import ctypes
import os
import queue
import signal
import subprocess
import threading
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from nlu.backend import NLUError
from nlu.config import RASA_ENV, RasaConfig

# Variables of our Python 3.11 environment that would leak into Rasa's Python 3.10.
_LEAKY = ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP")


_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True)


class RasaUnavailable(NLUError):
    """Rasa cannot be used here; the message says why (the factory then falls back to builtin)."""


def _die_with(parent: int) -> Callable[[], None]:
    """Run in the child before exec: SIGKILL it when its parent dies (or if that already happened)."""

    def arm() -> None:
        _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
        if os.getppid() != parent:  # the parent died between fork and prctl
            os.kill(os.getpid(), signal.SIGKILL)

    return arm


class _Spawner:
    """Forks every child from one daemon thread that lives as long as the process (see above)."""

    def __init__(self) -> None:
        self._requests: queue.SimpleQueue[tuple[Callable[[], subprocess.Popen[bytes]], Future[Any]]] = (
            queue.SimpleQueue()
        )
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    def run(self, start: Callable[[], subprocess.Popen[bytes]]) -> subprocess.Popen[bytes]:
        with self._lock:
            if self._thread is None or not self._thread.is_alive():  # also after a fork of this process
                self._thread = threading.Thread(target=self._serve, name="rasa-spawner", daemon=True)
                self._thread.start()
        done: Future[subprocess.Popen[bytes]] = Future()
        self._requests.put((start, done))
        return done.result()

    def _serve(self) -> None:
        while True:
            start, done = self._requests.get()
            try:
                done.set_result(start())
            except BaseException as error:  # handed to the caller, who raises it
                done.set_exception(error)


_SPAWNER = _Spawner()


def stop(process: subprocess.Popen[bytes], grace_s: float) -> None:
    """SIGTERM the child's process group, SIGKILL it after ``grace_s`` (at once when 0)."""
    if process.poll() is not None:
        return
    try:
        if grace_s > 0:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=grace_s)
                return
            except subprocess.TimeoutExpired:
                pass
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    except ProcessLookupError:
        pass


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

    def spawn(
        self, command: list[str], out: IO[bytes], extra_env: dict[str, str] | None = None
    ) -> subprocess.Popen[bytes]:
        """Start a Rasa process in the work directory, output to ``out``, that dies with us."""
        parent = os.getpid()
        return _SPAWNER.run(
            lambda: subprocess.Popen(
                command, cwd=self.work_dir, env=self.environ() | (extra_env or {}), stdout=out,
                stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True,
                preexec_fn=_die_with(parent),  # runs prctl and getppid only: safe beside threads
            )
        )  # fmt: skip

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
