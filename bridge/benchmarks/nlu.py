"""``apprentice bench nlu``: parse latency per backend (p50/p95), in process and over Zenoh.

Every utterance of corpora/nlu/test.yml is parsed ``--passes`` times, one call per utterance, after a
warm-up. Wall-clock figures depend on the machine's load; ``cpu_p50_ms`` (this process's CPU time)
does not, but misses the work a Rasa server does in its own process. ``measure`` takes any parse
function, so the over-Zenoh figure (a query on nlu/parse) can be measured the same way and stored
under ``over_zenoh``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

NAME = "nlu"
HELP = "NLU parse latency p50/p95 per backend (in process and over Zenoh)"
TARGET_P50_MS = {"builtin": 15.0, "rasa": 30.0}
_WARMUP = 5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--backends", default="builtin,rasa", help="comma-separated backends to measure")
    parser.add_argument("--passes", type=int, default=3, help="passes over the test utterances")
    parser.add_argument(
        "--state-dir", type=Path, default=None, help="models and Rasa's HOME (default $APPRENTICE_STATE_DIR)"
    )


def measure(parse: Callable[[str], object], utterances: Sequence[str], passes: int) -> dict[str, Any]:
    """Latency figures of ``parse`` over ``utterances``, in milliseconds."""
    for text in utterances[:_WARMUP]:
        parse(text)
    wall, cpu = [], []
    for _ in range(passes):
        for text in utterances:
            start, start_cpu = time.perf_counter(), time.process_time()
            parse(text)
            wall.append((time.perf_counter() - start) * 1000.0)
            cpu.append((time.process_time() - start_cpu) * 1000.0)
    ms = np.array(wall)
    return {
        "n": len(wall),
        "p50_ms": round(float(np.percentile(ms, 50)), 2),
        "p95_ms": round(float(np.percentile(ms, 95)), 2),
        "mean_ms": round(float(ms.mean()), 2),
        "max_ms": round(float(ms.max()), 2),
        # CPU time of this process only: robust to a loaded machine, but blind to a server's work.
        "cpu_p50_ms": round(float(np.percentile(cpu, 50)), 2),
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    from bridge.paths import state_dir
    from nlu import NLUConfig, RasaUnavailable, corpus
    from nlu.builtin import BuiltinBackend
    from nlu.rasa_backend import RasaBackend

    utterances = [ex.text for ex in corpus.load(corpus.TEST_FILE)]
    in_process: dict[str, Any] = {}
    over_zenoh: dict[str, Any] = {}
    for name in [b.strip() for b in args.backends.split(",") if b.strip()]:
        config = NLUConfig(backend=name, state_dir=args.state_dir or state_dir())
        start = time.perf_counter()
        try:
            backend = (
                RasaBackend(config) if name == "rasa" else BuiltinBackend(corpus.load(config.train_file))
            )
        except RasaUnavailable as exc:
            in_process[name] = {"unavailable": str(exc)}
            continue
        with backend:
            ready_s = round(time.perf_counter() - start, 2)
            in_process[name] = measure(backend.parse, utterances, args.passes) | {
                "ready_s": ready_s,
                "target_p50_ms": TARGET_P50_MS.get(name),
            }
            over_zenoh[name] = _over_zenoh(backend, utterances, args.passes)
    return {
        "utterances": len(utterances),
        "passes": args.passes,
        "in_process": in_process,
        "over_zenoh": over_zenoh,
    }


def _over_zenoh(backend: Any, utterances: Sequence[str], passes: int) -> dict[str, Any]:
    """The same parses as queries on ``nlu/parse``, to an NLU node on another session over loopback TCP."""
    from bridge import protocol
    from bridge.node import request, wait_alive
    from bridge.nodes.nlu import NLUNode
    from bridge.world import open_loopback_pair

    with open_loopback_pair() as (server, client):
        node = NLUNode(server, "local", backend=backend)
        node.start()
        wait_alive(client, "local", "nlu", timeout=30)
        key = protocol.key("local", protocol.NLU_PARSE)
        figures = measure(lambda text: request(client, key, {"text": text}, timeout=30), utterances, passes)
        node.close()  # the backend stays open: the node did not make it
    return figures
