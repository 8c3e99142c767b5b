"""The service's processes (issue 17, F13): its Rasa children die with it, and a signal ends it fast.

Real processes: ``apprentice serve --nodes nlu`` with the real Rasa of ``.venv-rasa`` (skipped, with
the reason printed, only where it is absent) or the stand-in ``tests/nlu/fake_rasa.py`` (a real HTTP
server process, no Rasa). The tests of a running real server start it from the model the session
trains once (the ``trained_rasa`` fixture of tests/conftest.py), so they run in a fresh clone too.
Each service gets its own state directory, so its children are found by that path in their command
lines, even after they were re-parented to init.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest
import zenoh

from bridge.config import ZenohSettings
from bridge.node import wait_alive

if TYPE_CHECKING:
    from tests.conftest import TrainedRasa

REPO = Path(__file__).resolve().parents[2]
REAL_RASA = REPO / ".venv-rasa" / "bin" / "rasa"
FAKE = REPO / "tests" / "nlu" / "fake_rasa.py"
SHUTDOWN_S = 2.0  # the promise: SIGTERM ends the service within 2 s at any moment
CHILDREN_GONE_S = 30.0  # an orphan lives on for good; a dying child on a loaded machine, a moment
pytestmark = pytest.mark.slow


def _processes_under(state: Path) -> list[tuple[int, str]]:
    """Live processes whose command line names ``state`` (pid, command line)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode("utf-8", "replace")
            state_line = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if str(state) in cmdline and state_line[0] != "Z":
            found.append((int(entry.name), cmdline))
    return found


def _wait_for(what: str, condition: object, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():  # type: ignore[operator]
            return
        time.sleep(0.2)
    raise AssertionError(f"not seen within {timeout:.0f} s: {what}")


def _child(state: Path, *words: str) -> list[tuple[int, str]]:
    return [(pid, line) for pid, line in _processes_under(state) if all(w in line for w in words)]


@pytest.fixture
def fake_rasa(tmp_path: Path) -> Path:
    """A venv-shaped bin/ with the stand-in `rasa` script and a `python` (as RasaEnv expects)."""
    bin_dir = tmp_path / "venv" / "bin"
    bin_dir.mkdir(parents=True)
    exe = bin_dir / "rasa"
    exe.write_text(f"#!{sys.executable}\nimport runpy\nrunpy.run_path({str(FAKE)!r}, run_name='__main__')\n")
    exe.chmod(0o755)
    (bin_dir / "python").symlink_to(sys.executable)
    return exe


@pytest.fixture
def state(tmp_path: Path) -> Iterator[Path]:
    path = tmp_path / "state"
    path.mkdir()
    yield path
    for pid, _line in _processes_under(path):  # never leave one behind, even when a test fails
        os.kill(pid, signal.SIGKILL)


def _serve(state: Path, rasa: Path, port: int = 0) -> subprocess.Popen[bytes]:
    env = {**os.environ, "APPRENTICE_STATE_DIR": str(state), "APPRENTICE_RASA": str(rasa)}
    listen = f"tcp/127.0.0.1:{port}"
    command = [sys.executable, "-m", "bridge.cli", "serve", "--nodes", "nlu", "--listen", listen]
    log = (state / "serve.log").open("wb")
    return subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT, cwd=REPO)


def _needs_real_rasa() -> None:
    if not REAL_RASA.is_file():
        reason = f"no Rasa at {REAL_RASA} (make setup with Python 3.10 creates .venv-rasa)"
        print(reason)
        pytest.skip(reason)


def _seed_models(state: Path, trained: TrainedRasa) -> Path:
    """The session's trained model and threshold in this state directory, so the real server starts
    without minutes of training; the executable they were trained with (their cache key names it)."""
    shutil.copytree(trained.models, state / "nlu" / "rasa" / "models")
    return trained.executable


def _sigterm_ends_it(service: subprocess.Popen[bytes], state: Path) -> None:
    service.send_signal(signal.SIGTERM)
    try:
        service.wait(timeout=SHUTDOWN_S)
    except subprocess.TimeoutExpired:
        service.kill()
        raise AssertionError(f"the service was still running {SHUTDOWN_S} s after SIGTERM") from None
    _wait_for("no child left", lambda: not _processes_under(state), CHILDREN_GONE_S)


def _kill_9_leaves_no_child(service: subprocess.Popen[bytes], state: Path) -> None:
    service.kill()
    service.wait()
    _wait_for("no orphan left", lambda: not _processes_under(state), CHILDREN_GONE_S)


def test_kill_9_leaves_no_stand_in_rasa_server(state: Path, fake_rasa: Path) -> None:
    service = _serve(state, fake_rasa)
    _wait_for("the server running", lambda: _child(state, "rasa", "run", "--enable-api"), 120)
    _kill_9_leaves_no_child(service, state)


def test_sigterm_ends_the_running_service_and_its_stand_in_server(
    state: Path, fake_rasa: Path, free_port: int
) -> None:
    _sigterm_ends_it_running(state, fake_rasa, free_port)


def test_sigterm_ends_the_running_service_and_its_real_rasa_server(
    state: Path, free_port: int, trained_rasa: TrainedRasa
) -> None:
    _sigterm_ends_it_running(state, _seed_models(state, trained_rasa), free_port)


def _sigterm_ends_it_running(state: Path, rasa: Path, port: int) -> None:
    """Once every node is up (its liveliness token seen), SIGTERM closes them and exits 0."""
    service = _serve(state, rasa, port)
    settings = ZenohSettings(listen=[], connect=[f"tcp/127.0.0.1:{port}"])
    _wait_for("the service listening", lambda: service.poll() is not None or _listening(port), 120)
    with zenoh.open(settings.to_zenoh()) as client:
        assert wait_alive(client, "local", "nlu", timeout=300), "the NLU node never came up"
    assert _child(state, "rasa", "run", "--enable-api")
    _sigterm_ends_it(service, state)
    assert service.returncode == 0, (state / "serve.log").read_text()


def test_sigterm_while_the_service_starts_ends_it(state: Path, fake_rasa: Path) -> None:
    service = _serve(state, fake_rasa)
    _wait_for("the server starting", lambda: _child(state, "rasa", "run", "--enable-api"), 120)
    _sigterm_ends_it(service, state)


def _listening(port: int) -> bool:
    with socket.socket() as probe:
        return probe.connect_ex(("127.0.0.1", port)) == 0


def test_sigterm_during_first_start_rasa_training_ends_the_service(state: Path) -> None:
    """The probe: SIGTERM during the first-start training, and the service had not exited 15 s later."""
    _needs_real_rasa()
    service = _serve(state, REAL_RASA)
    _wait_for("Rasa training", lambda: _child(state, "rasa", "train", "nlu"), 180)
    time.sleep(2.0)  # well inside the training (it takes minutes)
    _sigterm_ends_it(service, state)


def test_kill_9_during_first_start_rasa_training_leaves_no_orphan(state: Path) -> None:
    _needs_real_rasa()
    service = _serve(state, REAL_RASA)
    _wait_for("Rasa training", lambda: _child(state, "rasa", "train", "nlu"), 180)
    _kill_9_leaves_no_child(service, state)


def test_kill_9_leaves_no_real_rasa_server(state: Path, trained_rasa: TrainedRasa) -> None:
    """The probe: each kill -9 of the service orphaned its `rasa run` (~584 MB and a port each)."""
    service = _serve(state, _seed_models(state, trained_rasa))
    _wait_for("the Rasa server", lambda: _child(state, "rasa", "run", "--enable-api"), 300)
    _kill_9_leaves_no_child(service, state)


def test_a_child_spawned_by_a_passing_thread_outlives_that_thread(tmp_path: Path) -> None:
    """The parent-death signal fires when the forking *thread* ends: children are forked by one
    long-lived thread, so a server (re)started from a worker that then ends is not killed with it."""
    import threading

    from nlu.rasa_env import RasaEnv, stop

    env = RasaEnv(executable=Path("/bin/sleep"), state_dir=tmp_path / "rasa")
    env.prepare()
    started: list[subprocess.Popen[bytes]] = []
    with (tmp_path / "out.log").open("wb") as out:
        worker = threading.Thread(target=lambda: started.append(env.spawn(["/bin/sleep", "60"], out)))
        worker.start()
        worker.join()
    time.sleep(0.5)
    assert started[0].poll() is None, "the child died with the thread that asked for it"
    stop(started[0], grace_s=0.5)
    assert started[0].poll() is not None


def test_a_child_dies_when_its_parent_is_killed(tmp_path: Path) -> None:
    """kill -9 of any process that spawned through RasaEnv.spawn takes the child with it."""
    marker = tmp_path / "child-of-this-test"
    script = (
        "import sys, time\nfrom pathlib import Path\nfrom nlu.rasa_env import RasaEnv\n"
        f"env = RasaEnv(executable=Path('/bin/sleep'), state_dir=Path({str(tmp_path / 'rasa')!r}))\n"
        "env.prepare()\n"
        f"env.spawn(['/bin/sh', '-c', 'sleep 60; : {marker}'], open('/dev/null', 'wb'))\n"
        "print('spawned', flush=True)\ntime.sleep(60)\n"
    )
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, cwd=REPO)
    assert parent.stdout is not None and parent.stdout.readline() == b"spawned\n"
    _wait_for("the child", lambda: _processes_under(marker), 10)
    parent.kill()
    parent.wait()
    _wait_for("the child gone", lambda: not _processes_under(marker), 5)
