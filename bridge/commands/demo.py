"""``apprentice demo``: the main job on the embedded default, with nothing attached.

Starts the robot's nodes on Zenoh, plays a teaching conversation against the synthetic scene,
prints the transcript with timings and the learned knowledge, and writes a PNG summary.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from bridge.commands.serve import add_service_arguments, service_config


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
    add_service_arguments(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from bridge.demo import PLANS, format_transcript, run_demo, write_summary
    from bridge.world import RobotService
    from dialogue.similarity import EmbeddingSimilarity

    config = service_config(args)
    if args.memory is None:
        config.memory = args.out / "memory.sqlite"
    print("starting the robot's nodes (camera, vision, NLU, memory) ...", file=sys.stderr)
    service = RobotService(config, paced=False)  # a live camera: the timings are the real ones
    try:
        report = run_demo(service, EmbeddingSimilarity(), PLANS[args.plan], args.record)
    finally:
        service.close()
    summary = args.out / "summary.png"
    write_summary(report, summary)
    if args.json:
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
            "summary": str(summary),
        }
        print(json.dumps(result, indent=2))
    else:
        print(format_transcript(report))
        print(f"summary of what was learned: {summary}")
    return 0
