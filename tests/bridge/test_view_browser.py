"""The live view in a real browser: a short replay with --view, Rerun's web viewer loaded in headless
Chromium, and the recording the viewer itself holds (its ``save_recording`` API) read back with
the SDK — so the check is what the page shows, not pixel luck."""

from __future__ import annotations

import base64
import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import urllib.request
from collections import Counter
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from websockets.sync.client import ClientConnection, connect

from tests.bridge.test_view import FRAMES, rows, write_session

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",  # software WebGL: no GPU here
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1600,1000",
    "--remote-debugging-port=0",
]
LOAD_TIMEOUT_S = 150.0  # ~20 s on a quiet machine; minutes when 9 jobs share 2 cores
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"),
]
# The viewer's own recording as RRD bytes in base64, or null while it has none yet.
SAVE_RECORDING = """(() => {
  let bytes;
  try { bytes = window._handle.save_recording(); } catch (e) { return null; }
  let text = "";
  for (let i = 0; i < bytes.length; i += 8192) {
    text += String.fromCharCode.apply(null, bytes.subarray(i, i + 8192));
  }
  return btoa(text);
})()"""


class DevTools:
    """The Chrome DevTools protocol over one page's websocket: commands in, their results out."""

    def __init__(self, socket: ClientConnection) -> None:
        self.socket = socket
        self.sent = 0

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        self.sent += 1
        self.socket.send(json.dumps({"id": self.sent, "method": method, "params": params}))
        while True:
            message = json.loads(self.socket.recv(timeout=LOAD_TIMEOUT_S))
            if message.get("id") == self.sent:
                assert "error" not in message, message
                return dict(message["result"])

    def evaluate(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        assert "exceptionDetails" not in result, result
        return result["result"].get("value")


@contextlib.contextmanager
def browser(profile: Path) -> Iterator[DevTools]:
    """Headless Chromium on a fresh profile, its DevTools endpoint on a free loopback port."""
    assert CHROMIUM is not None
    process = subprocess.Popen(
        [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", "about:blank"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        port_file = profile / "DevToolsActivePort"
        _wait(lambda: port_file.exists() and len(port_file.read_text().split()) >= 2, "chromium to start")
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json") as answer:
            page = next(t for t in json.load(answer) if t["type"] == "page")
        with connect(page["webSocketDebuggerUrl"], max_size=None) as socket:
            yield DevTools(socket)
    finally:
        process.terminate()
        process.wait(timeout=10)


@contextlib.contextmanager
def replay_with_view(recording: Path) -> Iterator[tuple[str, subprocess.Popen[str]]]:
    """``apprentice replay --view`` run to its end; yields the viewer URL while the view stays up."""
    command = [sys.executable, "-m", "bridge.cli", "replay", str(recording), "--features", "handmade"]
    command += ["--view", "--view-rate", "100"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        assert process.stderr is not None
        for line in process.stderr:  # "view: open URL" first, "replay done; ..." when it has finished
            if line.startswith("view: open "):
                url = line.split()[-1]
            if line.startswith("replay done"):
                break
        assert url is not None and url.startswith("http://127.0.0.1:"), "no viewer URL printed"
        yield url, process
    finally:
        process.send_signal(signal.SIGINT)
        process.wait(timeout=30)


def _wait(
    condition: Any, what: str, seen: Callable[[], object] = lambda: None, timeout: float = LOAD_TIMEOUT_S
) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what} (last seen: {seen()})")
        time.sleep(0.25)


def test_the_web_viewer_shows_the_replayed_session(tmp_path: Path) -> None:
    recording = tmp_path / "session.mcap"
    write_session(recording, downscale_by=2)  # 320x240, as the shipped recording: less to draw
    with replay_with_view(recording) as (url, process), browser(tmp_path / "profile") as page:
        page.call("Page.navigate", url=url + "&renderer=webgl")  # WebGPU fails on the software rasteriser
        _wait(lambda: page.evaluate("typeof window._handle") == "object", "the viewer's wasm to start")
        assert page.evaluate("window._handle.has_panicked()") is False
        held = tmp_path / "viewer.rrd"
        drawn = ("/world/camera/color", "/world/segments", "/world/plane")
        counts: Counter[str] = Counter()

        def viewer_has_the_session() -> bool:  # the stream arrives after the page has started
            saved = page.evaluate(SAVE_RECORDING)
            if saved is None:
                return False
            held.write_bytes(base64.b64decode(saved))
            try:
                counts.clear()
                counts.update(rows(held))
            except ValueError:  # no recording in it yet (the blueprint comes first)
                return False
            # The viewer ingests what arrives a little per drawn frame: wait for every entity.
            return (
                counts["/dialogue/transcript"] == 4
                and counts["/world/camera/objects"] == FRAMES
                and all(counts[entity] > 0 for entity in drawn)
            )

        _wait(viewer_has_the_session, "the viewer to receive the session", lambda: dict(counts))
        time.sleep(2.0)  # a few frames for the software rasteriser to draw it
        shot = base64.b64decode(page.call("Page.captureScreenshot", format="png")["data"])
        (tmp_path / "view.png").write_bytes(shot)
        if os.environ.get("APPRENTICE_VIEW_SCREENSHOT"):  # docs/VIEW.md's picture, on request
            Path(os.environ["APPRENTICE_VIEW_SCREENSHOT"]).write_bytes(shot)
        assert process.poll() is None, "the view went down with the replay"
    assert shot.startswith(b"\x89PNG") and len(shot) > 10_000
    assert process.returncode == 0
