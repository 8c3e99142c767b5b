"""``apprentice bench soak``: the robot left on, camera running and nobody talking, for 30 minutes.

Camera (synthetic scene, 15 Hz, unpaced as in ``serve``), vision, memory, NLU (builtin) and dialogue
run on one Zenoh session, as ``serve --nodes all`` does. The object in the scene is taught once
(views collected by vision, learned by memory), then "what is this?" is asked at the start and again
at the end, after ``--seconds`` of silence. Meanwhile every ``vision/objects`` frame's tracked objects
are counted. A robot left on must not degrade (issue 17, F12: after a few minutes a stale second
track turned the answer into "I can see several objects"):

* the same answer at the start and at the end;
* the track count stable over the whole run, judged minute by minute: the expected count is the most
  frequent one in the first minute (``tracks_start``), and in every minute (``windows``: frames
  processed and the share of them with the expected count) at least 95 % of the processed frames
  have it and vision processed frames at all. (The earlier rule compared the first and the last
  minute only, and passed a 30-minute run with two tracks in 19,011 of its 26,977 frames.) Every
  count seen is listed (``frames_by_tracks``);
* process RSS growth below 10 % from the end of the warm-up to the end.

``--control-every S`` also sends a ``memory/labels`` request and an ``nlu/parse`` every S seconds and
counts the lost answers (the earlier soak's load; 0, the default: nobody talking).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

import psutil
import zenoh

NAME = "soak"
HELP = "the robot left on, camera running, nobody talking: answer, tracks and RSS stay put"
ROBOT = "local"
QUESTION = "what is this?"
ANSWER_QUIET_S = 3.0  # the answer is complete once the robot has been silent this long
ANSWER_TIMEOUT_S = 60.0
WINDOW_S = 60.0  # the track count is judged minute by minute
MIN_EXPECTED_SHARE = 0.95  # of each minute's processed frames, with the expected track count
RSS_GROWTH_LIMIT = 0.10


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=1800.0, help="silent run (default 1800)")
    parser.add_argument("--rate", type=float, default=15.0, help="camera frames per second")
    parser.add_argument("--scene", default="synthetic:mug", help="what the camera shows")
    parser.add_argument("--label", default="mug", help="what the object is taught as")
    parser.add_argument("--warmup", type=float, default=60.0, help="seconds before the first RSS reading")
    parser.add_argument("--features", default="default", help="feature extractor of the vision node")
    parser.add_argument("--control-every", type=float, default=0.0, help="seconds between control requests")


class _Watch:
    """The robot's lines, and the number of tracked objects in every processed frame, timestamped."""

    def __init__(self, client: zenoh.Session) -> None:
        from bridge import protocol

        self.lines: list[str] = []
        self.tracks: list[tuple[float, int]] = []  # (monotonic time, tracked objects in view)
        self._changed = threading.Condition()
        self._subscribers = [
            client.declare_subscriber(protocol.key(ROBOT, protocol.SPEECH_OUT), self._said),
            client.declare_subscriber(protocol.key(ROBOT, protocol.VISION_OBJECTS), self._seen),
        ]

    def _said(self, sample: zenoh.Sample) -> None:
        with self._changed:
            self.lines.append(str(json.loads(sample.payload.to_bytes())["text"]))
            self._changed.notify_all()

    def _seen(self, sample: zenoh.Sample) -> None:
        from bridge import protocol

        objects = protocol.VisionObjects.parse(sample.payload.to_bytes()).objects
        with self._changed:
            self.tracks.append((time.monotonic(), sum(o.in_view for o in objects)))

    def answer(self, since: int) -> list[str]:
        """The lines said after the first ``since``, once the robot has fallen silent."""
        deadline = time.monotonic() + ANSWER_TIMEOUT_S
        with self._changed:
            self._changed.wait_for(lambda: len(self.lines) > since, ANSWER_TIMEOUT_S)
            while time.monotonic() < deadline and self._more_within(len(self.lines), ANSWER_QUIET_S):
                pass
            return self.lines[since:]

    def _more_within(self, count: int, seconds: float) -> bool:
        """Whether a line beyond the first ``count`` comes within ``seconds`` (lock held)."""
        return self._changed.wait_for(lambda: len(self.lines) > count, seconds)

    def samples(self) -> list[tuple[float, int]]:
        with self._changed:
            return list(self.tracks)

    def counts(self, start: float, end: float) -> Counter[int]:
        with self._changed:
            return Counter(n for t, n in self.tracks if start <= t < end)

    def close(self) -> None:
        for subscriber in self._subscribers:
            subscriber.undeclare()


def _ask(client: zenoh.Session, watch: _Watch, text: str) -> list[str]:
    from bridge import protocol

    since = len(watch.lines)
    client.put(protocol.key(ROBOT, protocol.SPEECH_IN), json.dumps(protocol.SpeechIn(text).to_json()))
    return watch.answer(since)


def _teach(client: zenoh.Session, label: str) -> int:
    """Teach the object in view as ``label``: views collected by vision, learned by memory."""
    from bridge import protocol
    from bridge.ports import Client, Timeouts, ZenohMemory, collected_views

    request = protocol.CollectRequest(0, 30, 60.0, wait_for_object=True)
    reply = Client(client, ROBOT, "vision").call(request, protocol.CollectReply, timeout=90.0)
    views = collected_views(reply)
    if views is None:
        raise RuntimeError(f"vision collected no views to teach {label!r} from ({reply.status})")
    ZenohMemory(client, ROBOT, Timeouts()).learn(label, [views])
    return len(views.features)


def _control(client: zenoh.Session) -> tuple[int, int]:
    """One control request and one parse: (sent, answered)."""
    from bridge import protocol
    from bridge.node import RemoteError, RequestTimeout, request

    answered = 0
    for key, payload in ((protocol.MEMORY_LABELS, {}), (protocol.NLU_PARSE, {"text": QUESTION})):
        try:
            request(client, protocol.key(ROBOT, key), payload, timeout=5.0)
            answered += 1
        except (RemoteError, RequestTimeout):
            pass
    return 2, answered


def run(args: argparse.Namespace) -> dict[str, Any]:
    from bridge.node import wait_alive
    from bridge.service import ServiceConfig, factories
    from bridge.world import open_loopback_pair
    from nlu import NLUConfig

    process = psutil.Process()
    names = ["camera", "vision", "memory", "nlu", "dialogue"]
    with tempfile.TemporaryDirectory() as tmp, open_loopback_pair() as (server, client):
        config = ServiceConfig(
            scene=args.scene,
            rate_hz=args.rate,
            memory=Path(tmp) / "memory.sqlite",
            nlu=NLUConfig(backend="builtin"),
            features=args.features,
        )
        nodes = [f(server, ROBOT) for f in factories(names, config)]
        watch = _Watch(client)
        try:
            for node in nodes:
                node.start()
            for name in names:
                if not wait_alive(client, ROBOT, name, timeout=300):
                    raise RuntimeError(f"the {name} node did not come up")
            views = _teach(client, args.label)
            result = _silence(args, client, watch, process)
        finally:
            watch.close()
            for node in reversed(nodes):
                node.close()
    return {"scene": args.scene, "label": args.label, "views_taught": views, **result}


def _silence(
    args: argparse.Namespace, client: zenoh.Session, watch: _Watch, process: psutil.Process
) -> dict[str, Any]:
    """Ask, leave the robot alone for ``args.seconds`` (RSS read after the warm-up), ask again."""
    first = _ask(client, watch, QUESTION)
    started = time.monotonic()
    rss_start = None
    sent = answered = 0
    while (elapsed := time.monotonic() - started) < args.seconds:
        if rss_start is None and elapsed >= min(args.warmup, args.seconds / 2):
            rss_start = process.memory_info().rss
        if args.control_every > 0:
            done = _control(client)
            sent, answered = sent + done[0], answered + done[1]
        time.sleep(args.control_every if args.control_every > 0 else 1.0)
    ended = time.monotonic()
    rss_end = process.memory_info().rss
    last = _ask(client, watch, QUESTION)
    rss_start = rss_start or rss_end
    window = min(WINDOW_S, args.seconds / 2)
    begin, end = watch.counts(started, started + window), watch.counts(ended - window, ended)
    overall = watch.counts(started, ended)
    expected = begin.most_common(1)[0][0] if begin else None
    windows = track_windows(watch.samples(), started, ended, window, expected)
    growth = rss_end / rss_start - 1.0
    result = {
        "seconds": args.seconds,
        "rate_hz": args.rate,
        "answer_start": first,
        "answer_end": last,
        "same_answer": first == last,
        "frames_processed": sum(overall.values()),
        "processed_hz": round(sum(overall.values()) / max(ended - started, 1e-9), 2),
        "tracks_start": expected,
        "tracks_end": end.most_common(1)[0][0] if end else None,
        "frames_by_tracks": {str(k): v for k, v in sorted(overall.items())},
        "windows": windows,
        "worst_window_share": min((w["share"] for w in windows), default=0.0),
        "rss_start_mb": round(rss_start / 2**20, 1),
        "rss_end_mb": round(rss_end / 2**20, 1),
        "rss_growth": round(growth, 4),
    }
    if args.control_every > 0:
        result.update(control_sent=sent, control_lost=sent - answered)
    stable = tracks_stable(windows)
    result["tracks_stable"] = stable
    result["passed"] = bool(first == last and first and stable and growth < RSS_GROWTH_LIMIT)
    return result


def track_windows(
    samples: list[tuple[float, int]], started: float, ended: float, window: float, expected: int | None
) -> list[dict[str, Any]]:
    """Per ``window`` seconds from ``started`` (the last one takes the rest, up to ``ended``): frames
    processed and the share of them with ``expected`` tracked objects (0 where none was processed).
    ``samples``: (time, tracked objects) of every processed frame."""
    count = max(1, round((ended - started) / window))
    out = []
    for i in range(count):
        begin = started + i * window
        stop = ended if i == count - 1 else begin + window
        counts = Counter(n for t, n in samples if begin <= t < stop)
        frames = sum(counts.values())
        share = counts[expected] / frames if frames and expected is not None else 0.0
        out.append({"start_s": round(i * window, 1), "frames": frames, "share": round(share, 4)})
    return out


def tracks_stable(windows: list[dict[str, Any]]) -> bool:
    """Every window processed frames and ``MIN_EXPECTED_SHARE`` of them had the expected count."""
    return bool(windows) and all(w["frames"] > 0 and w["share"] >= MIN_EXPECTED_SHARE for w in windows)
