"""``apprentice bench soak``: the robot's nodes under synthetic frames at 15 Hz for ten minutes.

Camera, vision, memory and NLU run on one Zenoh session; a client sends a control request
(``memory/labels``) and an utterance parse (``nlu/parse``) every second and counts the answers. Reports the
process RSS at the start (after a warm-up) and at the end, its growth, frames published and
processed, and control messages lost (target: RSS growth ≤ 10 %, no control message lost).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any

import psutil

NAME = "soak"
HELP = "long run at 15 Hz: RSS growth and lost control messages"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=600.0, help="duration (default 600)")
    parser.add_argument("--rate", type=float, default=15.0, help="camera frames per second")
    parser.add_argument("--warmup", type=float, default=30.0, help="seconds before the first RSS reading")
    parser.add_argument("--features", default="default", help="feature extractor of the vision node")


def run(args: argparse.Namespace) -> dict[str, Any]:
    from bridge import protocol
    from bridge.node import RemoteError, RequestTimeout, request, wait_alive
    from bridge.nodes.camera import CameraNode
    from bridge.nodes.vision import VisionNode
    from bridge.service import ServiceConfig, factories
    from bridge.world import open_loopback_pair
    from nlu import NLUConfig

    process = psutil.Process()
    with tempfile.TemporaryDirectory() as tmp, open_loopback_pair() as (server, client):
        config = ServiceConfig(
            scene="synthetic:mug",
            rate_hz=args.rate,
            memory=Path(tmp) / "memory.sqlite",
            nlu=NLUConfig(backend="builtin"),
            features=args.features,
        )
        nodes = [f(server, "local") for f in factories(["camera", "vision", "memory", "nlu"], config)]
        for node in nodes:
            node.start()
        for node in nodes:
            wait_alive(client, "local", node.component, timeout=120)
        sent = answered = 0
        rss_start = None
        started = time.monotonic()
        while (elapsed := time.monotonic() - started) < args.seconds:
            if rss_start is None and elapsed >= min(args.warmup, args.seconds / 2):
                rss_start = process.memory_info().rss
            for key, payload in (
                (protocol.MEMORY_LABELS, {}),
                (protocol.NLU_PARSE, {"text": "what is this"}),
            ):
                sent += 1
                try:
                    request(client, protocol.key("local", key), payload, timeout=5.0)
                    answered += 1
                except (RemoteError, RequestTimeout):
                    pass
            time.sleep(1.0)
        rss_end = process.memory_info().rss
        camera = next(n for n in nodes if isinstance(n, CameraNode))
        vision = next(n for n in nodes if isinstance(n, VisionNode))
        published, processed = camera.published, vision.frames_processed
        for node in reversed(nodes):
            node.close()
    rss_start = rss_start or rss_end
    return {
        "seconds": args.seconds,
        "rate_hz": args.rate,
        "frames_published": published,
        "frames_processed": processed,
        "processed_hz": round(processed / args.seconds, 2),
        "control_sent": sent,
        "control_lost": sent - answered,
        "rss_start_mb": round(rss_start / 2**20, 1),
        "rss_end_mb": round(rss_end / 2**20, 1),
        "rss_growth": round(rss_end / rss_start - 1.0, 4),
    }
