"""Every scripted dialogue in corpora/dialogues against the real components (``apprentice test-dialogues``).

One long-lived robot service (camera, vision, NLU, memory on Zenoh) runs them all; each dialogue gets
a fresh memory. The builtin NLU backend keeps this in CI time; the Rasa backend has its own test.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from bridge.commands.test_dialogues import script_files
from bridge.paths import CORPORA
from bridge.service import ServiceConfig
from bridge.world import RobotService, world_factory
from dialogue.checker import format_result, run_script
from dialogue.script import Script, load_scripts
from dialogue.similarity import EmbeddingSimilarity
from nlu import NLUConfig

SCRIPTS = [s for path in script_files([CORPORA / "dialogues"]) for s in load_scripts(path)]


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RobotService]:
    memory = tmp_path_factory.mktemp("scripted") / "unused.sqlite"
    robot = RobotService(ServiceConfig(nlu=NLUConfig(backend="builtin"), memory=memory))
    yield robot
    robot.close()


@pytest.fixture(scope="module")
def similarity() -> EmbeddingSimilarity:
    return EmbeddingSimilarity()


def test_the_corpus_has_enough_dialogues() -> None:
    assert len(SCRIPTS) >= 20
    names = {s.name for s in SCRIPTS}
    assert any("paper V-A 1" in n for n in names) and any("paper V-A 2" in n for n in names)


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_dialogue(script: Script, service: RobotService, similarity: EmbeddingSimilarity) -> None:
    result = run_script(script, world_factory(service, similarity))
    assert result.passed, format_result(result)
