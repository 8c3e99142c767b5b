"""Ports that answer from other threads, as the Zenoh bridge's do: the manager and the checker cope."""

from __future__ import annotations

import threading
from pathlib import Path

from dialogue.checker import format_result, run_script
from dialogue.machine import DialogueManager
from dialogue.ports import CollectRequest
from dialogue.script import Script, load_scripts
from dialogue.simulated import SimulatedPerception, SimulatedWorld

PAPER = Path(__file__).resolve().parents[2] / "corpora" / "dialogues" / "paper.yml"


class ThreadedPerception(SimulatedPerception):
    """Collects on a timer thread, 50 ms after being asked."""

    def start_collect(self, request: CollectRequest) -> None:
        timer = threading.Timer(0.05, super().start_collect, args=(request,))
        timer.daemon = True
        timer.start()


class ThreadedWorld(SimulatedWorld):
    synchronous = False

    def __init__(self, script: Script) -> None:
        super().__init__(script)
        self.perception = ThreadedPerception(script.camera, self.perception.showing_frames)


def test_the_paper_dialogues_pass_with_asynchronous_perception() -> None:
    for script in load_scripts(PAPER):
        result = run_script(script, ThreadedWorld)
        assert result.passed, format_result(result)
        assert result.duration_s > 0.05  # it really waited for the other thread


def test_utterances_racing_with_view_events() -> None:
    (script,) = [s for s in load_scripts(PAPER) if "1" in s.name]
    world = ThreadedWorld(script)
    manager = DialogueManager(world.ports(), script.config())
    world.attach(manager)
    manager.on_user_utterance("What is this?")
    for _ in range(50):  # talking while the views arrive from the timer thread
        manager.on_user_utterance("help")
    threading.Event().wait(0.3)
    assert manager.state == "awaiting_feedback" and not manager.busy
    assert "It's a shampoo." in world.speech.said
