"""``apprentice bench dialogue``: the dialogue manager's own cost per turn (NLU, vision, learning excluded).

Turns replay the paper's first sample dialogue with the NLU result given (so no parsing is timed) against the
in-process simulation (whose perception and memory answer in microseconds), so the time measured is the
manager's: the state machine, conditions, templates, timers and state publication. Target: median <= 1 ms.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

NAME = "dialogue"
HELP = "dialogue-manager overhead per user turn (median target <= 1 ms)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--dialogues", type=int, default=300, help="paper dialogues replayed (4 turns each)")


def run(args: argparse.Namespace) -> dict[str, Any]:
    from dialogue.machine import DialogueManager
    from dialogue.ports import Intent, Understood
    from dialogue.script import parse_scripts
    from dialogue.simulated import SimulatedWorld

    script = parse_scripts(
        {
            "name": "bench",
            "settings": {"open_set": False},
            "knowledge": ["shampoo"],
            "camera": "synthetic:laundry_detergent",
            "turns": [{"user": "x"}],
        }
    )[0]
    turns = [
        ("What is this?", Understood(Intent.RECOGNIZE)),
        ("No, it's laundry detergent.", Understood(Intent.REJECT, 1.0, "laundry detergent")),
        ("Yes.", Understood(Intent.CONFIRM)),
        ("Forget the laundry detergent.", Understood(Intent.FORGET, 1.0, "laundry detergent")),
        ("Yes.", Understood(Intent.CONFIRM)),
    ]
    started = time.perf_counter()
    world = SimulatedWorld(script)
    manager = DialogueManager(world.ports())
    world.attach(manager)
    setup_ms = (time.perf_counter() - started) * 1000
    samples: list[float] = []
    per_turn: dict[str, list[float]] = {f"{i + 1}. {text}": [] for i, (text, _) in enumerate(turns)}
    for _ in range(args.dialogues):
        world.show(script.camera)  # a fresh showing, so every replay learns from complete views
        for i, (text, understood) in enumerate(turns):
            t0 = time.perf_counter_ns()
            manager.on_user_utterance(text, understood=understood)
            samples.append((time.perf_counter_ns() - t0) / 1e6)
            per_turn[f"{i + 1}. {text}"].append(samples[-1])
        if manager.state != "idle" or len(world.speech.said) != 6:
            raise RuntimeError(f"the benchmark dialogue went astray: {world.speech.said}")
        world.speech.said.clear()
        world.listener.changes.clear()
    samples.sort()
    return {
        "turn_ms_median": round(statistics.median(samples), 4),
        "turn_ms_p95": round(samples[int(0.95 * (len(samples) - 1))], 4),
        "turn_ms_max": round(samples[-1], 4),
        "turns": len(samples),
        "turn_ms_median_by_turn": {text: round(statistics.median(v), 4) for text, v in per_turn.items()},
        "manager_setup_ms": round(setup_ms, 2),
        "target_ms_median": 1.0,
        "meets_target": statistics.median(samples) <= 1.0,
        "note": "'What is this?' includes 5 view events and a recognition, turn 3 ('Yes.') 30 progress "
        "events, the collection result and the learning call",
    }
