"""``apprentice record`` and ``apprentice replay``: teaching sessions to and from MCAP files."""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from bridge.commands.serve import add_network_arguments, add_service_arguments, service_config, settings_from
from bridge.view.options import add_view_arguments

if TYPE_CHECKING:
    from bridge.replay import ReplayResult


def register(verbs: argparse._SubParsersAction) -> None:
    record = verbs.add_parser("record", help="record a running session (frames, utterances, states) to MCAP")
    record.add_argument("--out", type=Path, required=True, metavar="FILE.mcap")
    record.add_argument("--no-frames", action="store_true", help="record everything but the camera frames")
    add_network_arguments(record)
    record.set_defaults(func=_record)

    replay = verbs.add_parser("replay", help="replay a recorded session headless through the real nodes")
    replay.add_argument("recording", type=Path, metavar="FILE.mcap")
    replay.add_argument("--speed", default="max", help="1 (recorded timing), any factor, or max (default)")
    replay.add_argument("--json", action="store_true", help="print turns, matches, knowledge as JSON")
    add_service_arguments(replay)
    add_view_arguments(replay)
    replay.set_defaults(func=_replay, nlu="builtin")


def _record(args: argparse.Namespace) -> int:
    import threading

    import zenoh

    from bridge.recording import SessionRecorder
    from bridge.runtime import wait_until

    stop = threading.Event()
    with zenoh.open(settings_from(args).to_zenoh()) as session:
        recorder = SessionRecorder(session, args.robot, args.out, frames=not args.no_frames)
        print(f"recording apprentice/{args.robot}/** into {args.out}; Ctrl-C to stop", file=sys.stderr)
        try:
            wait_until(stop)
        except KeyboardInterrupt:
            pass
        finally:
            recorder.close()
    return 0


def _replay(args: argparse.Namespace) -> int:
    from bridge.node import wait_alive
    from bridge.nodes.dialogue import DialogueNode
    from bridge.ports import Client
    from bridge.replay import check_recording, replay
    from bridge.service import factories
    from bridge.view.attach import attached_view
    from bridge.world import open_loopback_pair
    from vision.recording import RecordingError

    try:
        check_recording(args.recording)  # a damaged file fails whole, before any node starts
    except RecordingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    speed = None if args.speed == "max" else float(args.speed)
    config = service_config(args)
    robot = "replay"
    with tempfile.TemporaryDirectory(prefix="apprentice-replay-") as tmp:
        if args.memory is None:
            config.memory = Path(tmp) / "memory.sqlite"
        with open_loopback_pair() as (server, client), attached_view(client, robot, args) as view:
            nodes = [f(server, robot) for f in factories(["vision", "memory", "nlu", "dialogue"], config)]
            for node in nodes:
                node.start()
            try:
                for component in ("vision", "memory", "nlu", "dialogue"):
                    wait_alive(client, robot, component, timeout=120)
                dialogue = next(n for n in nodes if isinstance(n, DialogueNode))
                result = replay(args.recording, client, robot, speed, dialogue)
                labels = Client(client, robot, "memory").ask("memory/labels", {}, timeout=30)["labels"]
                result.knowledge = [item["label"] for item in labels]
            except RecordingError as exc:
                print(f"error: {exc}", file=sys.stderr)
                return 2
            finally:
                for node in reversed(nodes):
                    node.close()
            _print_result(result, args.json)
            if view is not None and view.server is not None:  # scrub the replay on its timeline
                view.hold(f"replay done; the view stays up at {view.server.url}")
    return 0


def _print_result(result: ReplayResult, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result.to_json(), indent=2), flush=True)
    else:
        for turn in result.turns:
            mark = "  " if turn.matched else "! "
            if turn.user is not None:
                print(f"{mark}user: {turn.user}")
            for expected, actual in zip(turn.expected, turn.actual, strict=False):
                print(f"{mark}robot: {actual}" + ("" if expected == actual else f"   (recorded: {expected})"))
        summary = result.to_json()
        counts = f"{summary['matched']} matched, {summary['mismatched']} mismatched"
        print(f"{counts}; knowledge: {result.knowledge}", flush=True)
