"""A stand-in for the `rasa` executable: `train nlu` writes a model file, `run` serves a tiny HTTP API.

It lets the tests drive RasaBackend's process management (training cache, readiness, death, restart,
stop) in a second or two, without Rasa. Intents are chosen by keyword; that is all the tests need.
"""

from __future__ import annotations

import json
import os
import sys
from http.server import BaseHTTPRequestHandler, HTTPServer
from pathlib import Path


class _Handler(BaseHTTPRequestHandler):
    def do_GET(self) -> None:
        self._reply(200, {"model_file": "fake.tar.gz"} if self.path == "/status" else {})

    def do_POST(self) -> None:
        body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
        text = str(body["text"])
        if "bad request" in text:
            self._reply(400, {"error": "bad"})
            return
        intent = "greet" if "hello" in text else "request_learn"
        ranking = [{"name": intent, "confidence": 0.9}, {"name": "out_of_scope", "confidence": 0.1}]
        self._reply(200, {"text": text, "intent": ranking[0], "intent_ranking": ranking, "entities": []})

    def _reply(self, status: int, payload: dict[str, object]) -> None:
        data = json.dumps(payload).encode()
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(data)))
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, format: str, *args: object) -> None:
        """Quiet."""


def main(args: list[str]) -> int:
    home = Path(os.environ["HOME"])
    if args[:2] == ["train", "nlu"]:
        out, name = args[args.index("--out") + 1], args[args.index("--fixed-model-name") + 1]
        Path(out, f"{name}.tar.gz").write_bytes(b"fake model")
        with (home / "trainings.log").open("a") as log:
            log.write(" ".join(args) + "\n")
        return 0
    if args[:1] == ["run"]:
        (home / "telemetry.env").write_text(os.environ.get("RASA_TELEMETRY_ENABLED", ""))
        HTTPServer(("127.0.0.1", int(args[args.index("--port") + 1])), _Handler).serve_forever()
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
