"""Rerun's web viewer and its gRPC proxy, served on an address we choose (loopback by default).

The SDK's own ``serve_grpc``/``serve_web_viewer`` listen on every interface (0.0.0.0) with no way
to choose, and anyone who reaches the port sees the camera. So the ``rerun`` binary that ships in
the rerun-sdk wheel runs as a child process with ``--bind``; the recording stream connects to it
like any Rerun SDK, and the web viewer (bundled in the wheel, no internet needed) is served by it.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import tempfile
import time
import uuid
from pathlib import Path
from urllib.parse import quote

import rerun as rr

from bridge.view.options import LOOPBACK

START_TIMEOUT_S = 30.0
SERVER_MEMORY_LIMIT = "1GiB"  # the proxy keeps this much for late viewers, then drops the oldest


class ViewerError(RuntimeError):
    """The viewer could not be started (no rerun binary, a port taken, the server exited)."""


def rerun_binary() -> str:
    """The ``rerun`` executable of the installed rerun-sdk wheel."""
    try:
        import rerun_cli
    except ImportError:
        rerun_cli = None
    if rerun_cli is not None:
        candidate = Path(rerun_cli.__file__).with_name("rerun")
        if candidate.is_file():
            return str(candidate)
    found = shutil.which("rerun")
    if found is None:
        raise ViewerError("the rerun executable is missing: install rerun-sdk (requirements.txt)")
    return found


class ViewerServer:
    """A running Rerun web viewer and gRPC proxy; ``url`` opens the viewer on the live stream."""

    def __init__(self, address: str = LOOPBACK, web_port: int = 0, grpc_port: int = 0) -> None:
        self.address = address
        self.grpc_port = grpc_port or _free_port(address)
        self.web_port = web_port or _free_port(address)
        host = _host_for(address)
        self.grpc_uri = f"rerun+http://{host}:{self.grpc_port}/proxy"
        self.url = f"http://{host}:{self.web_port}/?url={quote(self.grpc_uri, safe='')}"
        self._log = tempfile.TemporaryFile()  # noqa: SIM115 - the server's output, kept while it runs
        command = [
            *_die_with_parent(),
            rerun_binary(),
            "--serve-web",
            "--bind",
            address,
            "--port",
            str(self.grpc_port),
            "--web-viewer-port",
            str(self.web_port),
            "--server-memory-limit",
            SERVER_MEMORY_LIMIT,
        ]
        if host != LOOPBACK:  # the viewer's page, served from this host, must reach the proxy
            command += ["--cors-allow-origin", f"http://{host}:{self.web_port}"]
        self._process = subprocess.Popen(
            command,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env={**os.environ, "RERUN_ANALYTICS": "false"},
        )
        try:
            self._wait_listening(host)
        except BaseException:
            self.close()
            raise

    @property
    def pid(self) -> int:
        return int(self._process.pid)

    def _wait_listening(self, host: str) -> None:
        deadline = time.monotonic() + START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self._process.poll() is not None:
                raise ViewerError(f"the Rerun viewer server exited: {self._output()}")
            if _accepts(host, self.grpc_port) and _accepts(host, self.web_port):
                return
            time.sleep(0.1)
        raise ViewerError(f"the Rerun viewer server did not listen within {START_TIMEOUT_S:.0f} s")

    def _output(self) -> str:
        self._log.seek(0)
        lines = self._log.read().decode(errors="replace").strip().splitlines()
        return lines[-1] if lines else f"exit code {self._process.returncode}"

    def close(self) -> None:
        if self._process.poll() is None:
            self._process.terminate()
            try:
                self._process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait(timeout=5)
        self._log.close()


def open_stream(server: ViewerServer | None, save: Path | None) -> rr.RecordingStream:
    """A recording stream sent to the viewer server and/or saved to ``save`` (an .rrd file)."""
    stream = rr.RecordingStream("apprentice", recording_id=str(uuid.uuid4()))
    sinks: list[rr.GrpcSink | rr.FileSink] = []
    if server is not None:
        sinks.append(rr.GrpcSink(server.grpc_uri))
    if save is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        sinks.append(rr.FileSink(str(save)))
    if not sinks:
        raise ValueError("a view needs a viewer or a file to save to")
    stream.set_sinks(*sinks)
    return stream


def _host_for(address: str) -> str:
    """The host a browser uses: the bind address, or this machine's name for every interface."""
    return socket.gethostname() if address in ("0.0.0.0", "::") else address


def _free_port(address: str) -> int:
    family = socket.AF_INET6 if ":" in address else socket.AF_INET
    with socket.socket(family) as sock:
        sock.bind((address, 0))
        return int(sock.getsockname()[1])


def _accepts(host: str, port: int) -> bool:
    try:
        with socket.create_connection((host, port), timeout=0.5):
            return True
    except OSError:
        return False


def _die_with_parent() -> list[str]:
    """A prefix that makes the child get SIGTERM when this process dies, so a killed verb leaves no
    viewer behind (util-linux ``setpriv``; a ``preexec_fn`` is unsafe with Zenoh's threads)."""
    setpriv = shutil.which("setpriv")
    return [setpriv, "--pdeathsig", "TERM", "--"] if setpriv else []
