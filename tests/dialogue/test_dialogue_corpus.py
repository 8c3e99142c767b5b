"""corpora/dialogues/: every scripted dialogue passes against the in-process simulation, and together they
cover every state, intent and time-out of the manager. The bridge runs the same files against the real
components (``apprentice test-dialogues``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dialogue.checker import ScriptWorld, format_result, run_script
from dialogue.machine import STATES
from dialogue.ports import Intent, Ports, Understood
from dialogue.script import Script, load_scripts
from dialogue.simulated import KeywordUnderstanding, SimulatedWorld

CORPUS = Path(__file__).resolve().parents[2] / "corpora" / "dialogues"
SCRIPTS = [s for path in sorted(CORPUS.glob("*.yml")) for s in load_scripts(path)]


INTENTS: set[str] = set()  # every intent the NLU produced or a script forced


class NotingUnderstanding(KeywordUnderstanding):
    def parse(self, text: str) -> Understood:
        result = super().parse(text)
        INTENTS.add(result.intent.value)
        return result


class CoverageWorld(SimulatedWorld):
    def ports(self) -> Ports:
        ports = super().ports()
        ports.understanding = NotingUnderstanding()
        return ports


WORLDS: list[CoverageWorld] = []


def world_factory(script: Script) -> ScriptWorld:
    world = CoverageWorld(script)
    WORLDS.append(world)
    for turn in script.turns:
        if turn.nlu is not None:
            INTENTS.add(turn.nlu.intent.value)
    return world


def test_the_corpus_is_big_enough() -> None:
    assert len(SCRIPTS) >= 20
    names = {s.name for s in SCRIPTS}
    assert "paper V-A 1, wrong recognition is corrected" in names
    assert "paper V-A 2, wrong entity is clarified" in names


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_dialogue(script: Script) -> None:
    result = run_script(script, world_factory)
    assert result.passed, format_result(result)


def test_every_state_intent_and_timeout_is_covered() -> None:
    if len(WORLDS) < len(SCRIPTS):
        pytest.skip("needs the whole corpus run first (run this file, not a single test)")
    changes = [c for w in WORLDS for c in w.listener.changes]
    assert {c.state for c in changes} | {c.previous for c in changes} == set(STATES)
    assert {i.value for i in Intent} <= INTENTS
    assert {"answer_timeout", "views_timeout"} <= {c.trigger for c in changes}
