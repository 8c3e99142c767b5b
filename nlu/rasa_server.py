"""A `rasa run --enable-api` subprocess on loopback: started, awaited, watched and stopped by us.

The server is ours alone: it listens on 127.0.0.1 at a free port, in its own process group (so
stopping it also stops any worker it forked), it dies with this process even on ``kill -9`` (see
:meth:`RasaEnv.spawn`), and a finaliser stops it if its owner forgets to.
"""

from __future__ import annotations

import json
import logging
import socket
import subprocess
import time
import urllib.error
import urllib.request
import weakref
from pathlib import Path
from typing import Any

from nlu.rasa_env import RasaEnv, RasaUnavailable, stop

log = logging.getLogger(__name__)
HOST = "127.0.0.1"
_POLL_S = 0.25
_STOP_GRACE_S = 0.5  # an NLU server holds nothing worth a long graceful shutdown (the service has 2 s)


class ServerDied(ConnectionError):
    """The server process exited or stopped answering."""


def free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


class RasaServer:
    def __init__(self, env: RasaEnv, model: Path, startup_timeout_s: float, request_timeout_s: float) -> None:
        self.env = env
        self.model = model
        self.startup_timeout_s = startup_timeout_s
        self.request_timeout_s = request_timeout_s
        self.port = 0
        self.process: subprocess.Popen[bytes] | None = None
        self._finalizer: weakref.finalize | None = None

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.port}"

    @property
    def log_file(self) -> Path:
        return self.env.state_dir / "server.log"

    def alive(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def start(self) -> None:
        """Start the server and wait until its model is loaded; RasaUnavailable if it never is."""
        self.stop()
        self.port = free_port()
        command = [
            str(self.env.executable), "run", "--enable-api", "--model", str(self.model),
            "--interface", HOST, "--port", str(self.port),
        ]  # fmt: skip
        with self.log_file.open("ab") as out:
            self.process = self.env.spawn(command, out)
        self._finalizer = weakref.finalize(self, stop, self.process, _STOP_GRACE_S)
        log.info("started Rasa server pid %d on %s", self.process.pid, self.url)
        self._wait_ready()

    def stop(self) -> None:
        if self._finalizer is not None:
            self._finalizer()  # idempotent; also detaches the finaliser
            self._finalizer = None
        self.process = None

    def parse(self, text: str) -> dict[str, Any]:
        """Rasa's /model/parse answer. ServerDied if the server is gone or hangs; urllib's HTTPError
        if it answered with an error status (a bad request, not a dead server)."""
        if not self.alive():
            raise ServerDied(f"Rasa server exited with code {self._exit_code()}")
        request = urllib.request.Request(
            f"{self.url}/model/parse",
            data=json.dumps({"text": text}).encode("utf-8"),
            headers={"Content-Type": "application/json"},
            method="POST",
        )
        try:
            with urllib.request.urlopen(request, timeout=self.request_timeout_s) as response:
                return dict(json.load(response))
        except urllib.error.HTTPError:
            raise
        except (urllib.error.URLError, OSError, TimeoutError) as exc:
            raise ServerDied(f"Rasa server at {self.url} did not answer: {exc}") from exc

    def _wait_ready(self) -> None:
        deadline = time.monotonic() + self.startup_timeout_s
        while time.monotonic() < deadline:
            if not self.alive():
                code = self._exit_code()
                self.stop()
                raise RasaUnavailable(
                    f"Rasa server exited with code {code} while starting:\n{self._log_tail()}"
                )
            if self._model_loaded():
                return
            time.sleep(_POLL_S)
        self.stop()
        raise RasaUnavailable(
            f"Rasa server not ready after {self.startup_timeout_s:.0f} s:\n{self._log_tail()}"
        )

    def _model_loaded(self) -> bool:
        try:
            with urllib.request.urlopen(f"{self.url}/status", timeout=2.0) as response:
                return bool(json.load(response).get("model_file"))
        except (OSError, ValueError):
            return False

    def _exit_code(self) -> int | None:
        return None if self.process is None else self.process.poll()

    def _log_tail(self) -> str:
        try:
            return self.log_file.read_bytes()[-2000:].decode("utf-8", "replace")
        except OSError:
            return ""
