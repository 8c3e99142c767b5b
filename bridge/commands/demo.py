"""``apprentice demo``: the main job on the embedded default, with nothing attached.

Starts the robot's nodes on Zenoh, plays a teaching conversation against the synthetic scene,
prints the transcript with timings and the learned knowledge, and writes a PNG summary.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from bridge.commands.serve import add_service_arguments, check_service, service_config
from bridge.view.options import add_view_arguments

if TYPE_CHECKING:
    from bridge.demo import DemoReport


def register(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser("demo", help="a scripted teaching conversation on the synthetic scene")
    parser.add_argument("--out", type=Path, default=Path("demo-output"), help="folder for the summary PNG")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument(
        "--plan",
        choices=["tour", "three"],
        default="tour",
        help="tour: seven showings incl. an unknown object; three: teach three, correct one, ask each",
    )
    parser.add_argument("--record", type=Path, metavar="FILE.mcap", help="record the session for replay")
    add_service_arguments(parser, scene=False)
    add_view_arguments(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    started = time.perf_counter()  # the wall time reported includes loading the libraries (~20 s)
    memory = _memory(args)
    print(f"starting the robot's nodes (camera, vision, NLU, memory at {memory}) ...", file=sys.stderr)
    from bridge.demo import PLANS, run_demo, write_summary
    from bridge.view.attach import opened_view
    from bridge.world import ROBOT, RobotService
    from dialogue.similarity import EmbeddingSimilarity

    config = service_config(args)
    with opened_view(args) as view:
        service = RobotService(config, paced=False)  # a live camera: the timings are the real ones
        service.memory_file = memory
        node = None if view is None else view.node(service.client, ROBOT)
        try:
            if node is not None:
                node.start()
            report = run_demo(service, EmbeddingSimilarity(), PLANS[args.plan], args.record)
        finally:
            if node is not None:
                node.close()
            service.close()
        summary = args.out / "summary.png"
        report.wall_s = time.perf_counter() - started
        write_summary(report, summary)
        _print_report(report, summary, args.json)
        if view is not None and view.server is not None:  # the robot is gone; its session stays to see
            view.hold(f"demo done; the view stays up at {view.server.url}")
    return 0


def _memory(args: argparse.Namespace) -> Path:
    """The demo's memory: ``--memory`` as given (checked, kept and learned into), else a new one in
    the output folder (the last demo's is replaced: the plan starts from a robot that knows nothing)."""
    if args.memory is not None:
        check_service(args, ["memory"])
        return Path(args.memory)
    memory = args.out / "memory.sqlite"
    for old in memory.parent.glob(memory.name + "*"):  # the database, its WAL and sidecar files
        old.unlink()
    args.memory = memory
    return memory


def _print_report(report: DemoReport, summary: Path, as_json: bool) -> None:
    from bridge.demo import format_transcript

    if as_json:
        lines = [{"speaker": x.speaker, "text": x.text, "at_s": round(x.at_s, 2)} for x in report.lines]
        recognitions = [
            {"scene": r.scene, "truth": r.truth, "answer": r.answer, "verdict": r.verdict}
            for r in report.recognitions
        ]
        episodes = [{"label": label, "seconds": round(t, 2)} for label, t in report.learn_episodes]
        result = {
            "lines": lines,
            "recognitions": recognitions,
            "learn_episodes": episodes,
            "knowledge": report.knowledge,
            "duration_s": round(report.duration_s, 2),
            "wall_s": round(report.wall_s, 2),
            "summary": str(summary),
        }
        print(json.dumps(result, indent=2), flush=True)
    else:
        print(format_transcript(report))
        print(f"summary of what was learned: {summary}", flush=True)
