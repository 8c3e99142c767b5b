"""TLS + user/password authentication with Zenoh's own configuration, across two processes.

A test CA and a server certificate are made at test time with the openssl CLI; an echo node in a
subprocess listens on ``tls/127.0.0.1:PORT`` and requires a login. A client with the CA and the
credentials talks to it; clients without credentials, with a wrong password, without the CA or
over plain TCP are refused and cannot exchange messages.
"""

from __future__ import annotations

import json
import queue
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
import zenoh

from bridge import protocol
from bridge.config import Mode, ZenohSettings
from bridge.node import wait_alive

ROBOT = "tlsbot"
USER, PASSWORD = "teacher", "s3cret-pw"
OPENSSL = shutil.which("openssl")
needs_openssl = pytest.mark.skipif(
    OPENSSL is None, reason="the openssl CLI is needed to make test certificates"
)
pytestmark = needs_openssl


@dataclass(frozen=True)
class Pki:
    ca: Path
    key: Path
    certificate: Path


def _openssl(*args: str) -> None:
    assert OPENSSL is not None
    subprocess.run([OPENSSL, *args], check=True, capture_output=True, timeout=30)


@pytest.fixture(scope="module")
def pki(tmp_path_factory: pytest.TempPathFactory) -> Pki:
    """A throw-away CA and a server certificate for localhost / 127.0.0.1 signed by it."""
    d = tmp_path_factory.mktemp("pki")
    ec = ("-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes")
    _openssl(
        "req",
        "-x509",
        *ec,
        "-keyout",
        str(d / "ca.key"),
        "-out",
        str(d / "ca.pem"),
        "-days",
        "1",
        "-subj",
        "/CN=apprentice test CA",
    )
    _openssl(
        "req", *ec, "-keyout", str(d / "server.key"), "-out", str(d / "server.csr"), "-subj", "/CN=localhost"
    )
    (d / "ext.cnf").write_text(
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\n"
        "keyUsage=digitalSignature\nextendedKeyUsage=serverAuth\n"
    )
    _openssl(
        "x509",
        "-req",
        "-in",
        str(d / "server.csr"),
        "-CA",
        str(d / "ca.pem"),
        "-CAkey",
        str(d / "ca.key"),
        "-CAcreateserial",
        "-out",
        str(d / "server.pem"),
        "-days",
        "1",
        "-extfile",
        str(d / "ext.cnf"),
    )
    return Pki(ca=d / "ca.pem", key=d / "server.key", certificate=d / "server.pem")


@pytest.fixture(scope="module")
def tls_endpoint(pki: Pki, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """An echo node listening on TLS only, requiring a user/password from its dictionary file."""
    d = tmp_path_factory.mktemp("server")
    users = d / "users.txt"
    users.write_text(f"{USER}:{PASSWORD}\n")
    server_config = {
        "transport": {
            "link": {
                "protocols": ["tls"],
                "tls": {"listen_private_key": str(pki.key), "listen_certificate": str(pki.certificate)},
            },
            "auth": {"usrpwd": {"dictionary_file": str(users)}},
        }
    }
    (d / "server.json5").write_text(json.dumps(server_config))
    endpoint = f"tls/127.0.0.1:{_free_port()}"
    command = [
        sys.executable,
        "-m",
        "bridge.cli",
        "serve",
        "--nodes",
        "echo",
        "--robot",
        ROBOT,
        "--listen",
        endpoint,
        "--zenoh-config",
        str(d / "server.json5"),
    ]
    proc = subprocess.Popen(command, stderr=subprocess.PIPE)
    try:
        _wait_until_served(endpoint, pki, proc)
        yield endpoint
    finally:
        returncode, err = _stop(proc)
    assert returncode == 0, err


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _client_config(
    tmp: Path,
    endpoint: str,
    *,
    ca: Path | None,
    user: str | None,
    password: str | None,
    mode: Mode = "client",
) -> zenoh.Config:
    link: dict[str, object] = {"tls": {"root_ca_certificate": str(ca)}} if ca else {}
    auth = {"usrpwd": {"user": user, "password": password}} if user else {}
    path = tmp / f"client-{time.monotonic_ns()}.json5"
    path.write_text(json.dumps({"transport": {"link": link, "auth": auth}}))
    return ZenohSettings(mode=mode, listen=[], connect=[endpoint], robot=ROBOT, config_file=path).to_zenoh()


def _echo_round_trip(session: zenoh.Session, timeout: float) -> str | None:
    """Say something on speech/in; the echo node's answer on speech/out, or None."""
    heard: queue.Queue[str] = queue.Queue()
    subscriber = session.declare_subscriber(
        protocol.key(ROBOT, protocol.SPEECH_OUT),
        lambda s: heard.put(json.loads(s.payload.to_bytes())["text"]),
    )
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:  # the subscription takes a moment to reach the node
            said = protocol.SpeechIn(text="This is a mug", stamp=time.time())
            session.put(protocol.key(ROBOT, protocol.SPEECH_IN), protocol.dumps(said.to_json()))
            try:
                return heard.get(timeout=0.5)
            except queue.Empty:
                continue
        return None
    finally:
        subscriber.undeclare()


def _wait_until_served(endpoint: str, pki: Pki, proc: subprocess.Popen[bytes]) -> None:
    tmp = Path(pki.ca).parent
    deadline = time.monotonic() + 90  # a loaded machine starts Python slowly
    while time.monotonic() < deadline:
        assert proc.poll() is None, (
            f"the TLS echo node exited: {proc.stderr.read().decode() if proc.stderr else ''}"
        )
        try:
            with zenoh.open(_client_config(tmp, endpoint, ca=pki.ca, user=USER, password=PASSWORD)):
                return
        except zenoh.ZError:
            time.sleep(0.3)
    pytest.fail(f"nothing listening on {endpoint} after 90 s")


@pytest.mark.slow  # the echo node runs in a subprocess
def test_client_with_ca_and_credentials_exchanges_messages(
    tls_endpoint: str, pki: Pki, tmp_path: Path
) -> None:
    config = _client_config(tmp_path, tls_endpoint, ca=pki.ca, user=USER, password=PASSWORD)
    with zenoh.open(config) as session:
        assert _echo_round_trip(session, timeout=60) == "You said: This is a mug"


@pytest.mark.slow  # the echo node runs in a subprocess
@pytest.mark.parametrize(
    ("ca", "user", "password"),
    [(True, None, None), (True, USER, "wrong"), (True, "intruder", PASSWORD), (False, USER, PASSWORD)],
    ids=["no-credentials", "wrong-password", "unknown-user", "no-ca"],
)
def test_client_is_refused(
    tls_endpoint: str, pki: Pki, tmp_path: Path, ca: bool, user: str | None, password: str | None
) -> None:
    config = _client_config(tmp_path, tls_endpoint, ca=pki.ca if ca else None, user=user, password=password)
    with pytest.raises(zenoh.ZError, match="Unable to connect"):
        zenoh.open(config)


@pytest.mark.slow  # the echo node runs in a subprocess
def test_peer_without_credentials_cannot_exchange_messages(
    tls_endpoint: str, pki: Pki, tmp_path: Path
) -> None:
    """A peer's session opens even when its link is refused, so check that nothing gets through."""
    config = _client_config(tmp_path, tls_endpoint, ca=pki.ca, user=None, password=None, mode="peer")
    with zenoh.open(config) as session:
        assert _echo_round_trip(session, timeout=3) is None


@pytest.mark.slow  # the echo node runs in a subprocess
def test_plain_tcp_to_the_tls_port_is_refused(tls_endpoint: str, tmp_path: Path) -> None:
    endpoint = tls_endpoint.replace("tls/", "tcp/")
    config = _client_config(tmp_path, endpoint, ca=None, user=USER, password=PASSWORD)
    with pytest.raises(zenoh.ZError):
        zenoh.open(config)


@pytest.mark.slow  # the echo node runs in a subprocess
def test_nodes_reach_each_other_through_a_tls_router(pki: Pki, tmp_path: Path) -> None:
    """The documented deployment: `apprentice router` on TLS + logins, a node and a client behind it."""
    users = tmp_path / "users.txt"
    users.write_text(f"{USER}:{PASSWORD}\n")
    tls = {"listen_private_key": str(pki.key), "listen_certificate": str(pki.certificate)}
    router_config = {
        "transport": {
            "link": {"protocols": ["tls"], "tls": tls},
            "auth": {"usrpwd": {"dictionary_file": str(users)}},
        }
    }
    node_config = {
        # Without this the session falls back to Zenoh's default peer listener, tcp/[::]:0, which
        # the TLS-only protocol list refuses (bridge.config leaves an empty listen list unset).
        "listen": {"endpoints": []},
        "transport": {
            "link": {"protocols": ["tls"], "tls": {"root_ca_certificate": str(pki.ca)}},
            "auth": {"usrpwd": {"user": USER, "password": PASSWORD}},
        },
    }
    (tmp_path / "router.json5").write_text(json.dumps(router_config))
    (tmp_path / "node.json5").write_text(json.dumps(node_config))
    endpoint = f"tls/127.0.0.1:{_free_port()}"
    cli = [sys.executable, "-m", "bridge.cli"]
    router = subprocess.Popen(
        [*cli, "router", "--listen", endpoint, "--zenoh-config", str(tmp_path / "router.json5")],
        stderr=subprocess.PIPE,
    )
    node = None
    try:
        _wait_until_served(endpoint, pki, router)
        node = subprocess.Popen(
            [
                *cli,
                "serve",
                "--nodes",
                "echo",
                "--robot",
                ROBOT,
                "--connect",
                endpoint,
                "--zenoh-config",
                str(tmp_path / "node.json5"),
            ],
            stderr=subprocess.PIPE,
        )
        config = _client_config(tmp_path, endpoint, ca=pki.ca, user=USER, password=PASSWORD)
        with zenoh.open(config) as session:
            assert wait_alive(session, ROBOT, "echo", timeout=90), "the echo node never joined via the router"
            assert _echo_round_trip(session, timeout=60) == "You said: This is a mug"
    finally:
        stopped = [_stop(proc) for proc in (node, router) if proc is not None]  # stop all, then check
    for returncode, err in stopped:
        assert returncode == 0, err


def _stop(proc: subprocess.Popen[bytes]) -> tuple[int, str]:
    proc.terminate()
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return proc.returncode, err.decode(errors="replace")


def test_example_configs_are_valid_zenoh_configs(repo_root: Path) -> None:
    files = sorted((repo_root / "corpora" / "zenoh").glob("*.json5"))
    assert files, "corpora/zenoh/ has no example config"
    for path in files:
        config = zenoh.Config.from_file(str(path))
        assert json.loads(config.get_json("scouting/multicast/enabled")) is False, path.name
