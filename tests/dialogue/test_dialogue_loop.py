"""The event loop every driver of the manager uses: events in order on one thread, timers, the idle signal."""

from __future__ import annotations

import threading

from dialogue.clock import ManualClock
from dialogue.loop import EventLoop
from dialogue.machine import DialogueManager
from dialogue.ports import Intent, Understood
from dialogue.script import parse_scripts
from dialogue.simulated import SimulatedWorld

SCRIPT = parse_scripts({"name": "loop", "camera": "synthetic:mug", "turns": [{"user": "x"}]})[0]


def _robot() -> tuple[SimulatedWorld, DialogueManager, ManualClock, EventLoop]:
    world = SimulatedWorld(SCRIPT)
    clock = ManualClock()
    manager = DialogueManager(world.ports(), clock=clock)
    world.attach(manager)
    return world, manager, clock, EventLoop(manager)


def test_events_run_on_the_loop_thread_and_the_robot_settles() -> None:
    world, manager, _clock, loop = _robot()
    threads: list[str] = []
    try:
        loop.post(lambda: threads.append(threading.current_thread().name))
        loop.post(
            manager.on_user_utterance,
            "This is a mug.",
            understood=Understood(Intent.REQUEST_LEARN, 1.0, "mug"),
        )
        assert loop.wait_idle(30.0)
        assert threads == ["dialogue:events"]
        assert world.speech.said == ["Did you say mug?"]
        assert manager.state == "confirming_label"
    finally:
        loop.close()


def test_a_due_timer_fires_while_events_never_pause() -> None:
    """Vision reports every frame: the queue may never be empty, and the answer time-out still fires."""
    world, manager, clock, loop = _robot()
    stop = threading.Event()

    def busy() -> None:  # always one more event queued
        if not stop.is_set():
            loop.post(busy)

    try:
        loop.post(
            manager.on_user_utterance,
            "This is a mug.",
            understood=Understood(Intent.REQUEST_LEARN, 1.0, "mug"),
        )
        loop.post(busy)
        loop.call(clock.advance, manager.config.answer_timeout_s + 1)
        for _ in range(3000):  # at most 30 s on a loaded machine
            if manager.state == "idle":
                break
            stop.wait(0.01)
        assert manager.state == "idle", world.speech.said
        assert world.speech.said[-1] == manager.templates.render("answer_timeout")
    finally:
        stop.set()
        loop.close()


def test_wait_idle_waits_for_what_must_arrive_first() -> None:
    _world, manager, _clock, loop = _robot()
    heard: list[str] = []
    try:
        assert not loop.wait_idle(0.2, ready=lambda: bool(heard))  # nothing arrived: not settled
        loop.post(heard.append, "hello")
        assert loop.wait_idle(30.0, ready=lambda: bool(heard))
        assert not manager.busy
    finally:
        loop.close()
