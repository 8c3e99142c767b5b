"""Every scripted dialogue in corpora/dialogues against the real components (``apprentice test-dialogues``).

One long-lived robot service (camera, vision, NLU, memory on Zenoh) runs them all; each dialogue gets
a fresh memory. The builtin NLU backend keeps this in CI time; the Rasa backend has its own test.
Features are the project's default (the shipped backbone) once vision/weights holds it; until then
the handmade features, so the dialogues still run against the real pipeline and learner.
"""

from __future__ import annotations

import itertools
import json
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from bridge import protocol
from bridge.commands.test_dialogues import script_files
from bridge.demo import DemoReport, Line, Recognised
from bridge.node import RemoteError, request, wait_alive
from bridge.nodes.camera import CameraNode, Showing
from bridge.paths import CORPORA
from bridge.service import ServiceConfig
from bridge.world import ROBOT, RobotService, open_loopback_pair, robot_factory
from dialogue.checker import format_result, run_script
from dialogue.script import Script, load_scripts
from dialogue.similarity import EmbeddingSimilarity
from nlu import NLUConfig
from vision.features import SHIPPED_WEIGHTS
from vision.frame import CameraIntrinsics, RGBDFrame
from vision.sources.base import Source

REPO = CORPORA.parent
SCRIPTS = [s for path in script_files([CORPORA / "dialogues"]) for s in load_scripts(path)]
# Known failures, each a shortfall an open issue names (script name -> reason): run as xfail.
KNOWN_FAILURES: dict[str, str] = {}


def _marked(script: Script) -> object:
    reason = KNOWN_FAILURES.get(script.name)
    marks = [pytest.mark.xfail(reason=reason, strict=False)] if reason else []
    return pytest.param(script, id=script.name, marks=marks)


def missing_captures(script: Script) -> list[str]:
    """The PCD files a script shows that are not on this machine (paths are relative to the repo)."""
    sources = [script.camera, *(t.show for t in script.turns if t.show is not None)]
    sources += [item.source for item in script.knowledge]
    paths = {s.path for s in sources if s.kind == "pcd" and s.path}
    return sorted(p for p in paths if not (REPO / p).is_file())


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RobotService]:
    memory = tmp_path_factory.mktemp("scripted") / "unused.sqlite"
    features = "default" if SHIPPED_WEIGHTS.is_file() else "handmade"
    print(f"scripted dialogues with {features} features")
    robot = RobotService(ServiceConfig(nlu=NLUConfig(backend="builtin"), memory=memory, features=features))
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
@pytest.mark.parametrize("script", [_marked(s) for s in SCRIPTS])
def test_dialogue(script: Script, service: RobotService, similarity: EmbeddingSimilarity) -> None:
    missing = missing_captures(script)
    if missing:
        pytest.skip(f"real captures not found: {', '.join(missing)} (a user's clone has no ../shared)")
    result = run_script(script, robot_factory(service, similarity))
    assert result.passed, format_result(result)


# --- the camera plumbing the scripted world relies on ------------------------------------------------


class CountingSource(Source):
    """Frames 0..n-1 (the frame index in frame_id), counting how many were ever produced."""

    def __init__(self, n: int) -> None:
        self.n, self.produced = n, 0

    def frames(self) -> Iterator[RGBDFrame]:
        for i in range(self.n):
            self.produced += 1
            yield RGBDFrame(np.zeros((2, 2, 3), np.uint8), np.ones((2, 2), np.float32), TINY, frame_id=str(i))


TINY = CameraIntrinsics(2, 2, 1.0, 1.0, 1.0, 1.0)


def test_a_showing_is_rendered_once_even_when_played_part_way() -> None:
    source = CountingSource(3)
    showing = Showing(source)
    assert [f.frame_id for f in itertools.islice(showing.play(), 2)] == ["0", "1"]
    assert [f.frame_id for f in itertools.islice(showing.play(), 7)] == ["0", "1", "2", "0", "1", "2", "0"]
    assert source.produced == 3


def test_an_empty_source_ends_at_once() -> None:
    assert list(Showing(CountingSource(0)).play()) == []


def _image_folder(folder: Path, shades: list[int]) -> str:
    folder.mkdir()
    (folder / "intrinsics.json").write_text(
        json.dumps({"width": 4, "height": 4, "fx": 4, "fy": 4, "cx": 2, "cy": 2})
    )
    for i, shade in enumerate(shades):
        Image.fromarray(np.full((4, 4, 3), shade, np.uint8)).save(folder / f"{i:03d}_color.png")
        Image.fromarray(np.full((4, 4), 800, np.uint16)).save(folder / f"{i:03d}_depth.png")
    return f"images:{folder}"


def test_camera_shows_a_scene_for_n_frames_then_the_next(tmp_path: Path) -> None:
    table = _image_folder(tmp_path / "table", [10])
    shown = _image_folder(tmp_path / "object", [200, 201])
    seen: list[int] = []
    with open_loopback_pair() as (server, client):
        camera = CameraNode(server, ROBOT, scene=table, rate_hz=200.0)
        camera.start()
        try:
            assert wait_alive(client, ROBOT, "camera", 60)
            client.declare_subscriber(
                protocol.key(ROBOT, protocol.CAMERA_RGBD),
                lambda s: seen.append(int(protocol.parse_frame(s.payload.to_bytes()).color[0, 0, 0])),
            )
            request(
                client,
                protocol.key(ROBOT, protocol.CAMERA_SCENE),
                {"scene": shown, "frames": 3, "then": table},
                10,
            )
            deadline = time.monotonic() + 60  # until the table is back after the 3 frames, however slowly
            while not _table_after_showing(seen):
                assert time.monotonic() < deadline, f"frames seen: {seen}"
                time.sleep(0.05)
            with pytest.raises(RemoteError, match="frames"):
                request(client, protocol.key(ROBOT, protocol.CAMERA_SCENE), {"scene": shown, "frames": 0}, 10)
        finally:
            camera.close()
    start = seen.index(200)
    assert seen[start : start + 3] == [200, 201, 200]
    assert set(seen[start + 3 :]) == {10}  # then what "then" names (by default the bare table)


def _table_after_showing(seen: list[int]) -> bool:
    """Whether a frame of the table (shade 10) has come after the shown object's (200, 201)."""
    return 200 in seen and 10 in seen[seen.index(200) :]


# --- the demo's report ------------------------------------------------------------------------------


def test_demo_measures_each_learning_episode_from_yes_to_finished() -> None:
    report = DemoReport(
        lines=[
            Line("user", "This is a mug.", 0.0),
            Line("robot", "Did you say mug?", 0.1),
            Line("user", "Yes.", 1.0),
            Line("robot", "Ok, could you show me the mug?", 1.1),
            Line("robot", "I finished learning the mug.", 4.5),
            Line("user", "Yes.", 6.0),  # a confirmed recognition: no learning follows
            Line("robot", "Great!", 6.1),
        ]
    )
    assert report.learn_episodes == [("mug", 3.5)]


@pytest.mark.parametrize(
    ("answer", "known", "verdict"),
    [("mug", True, "right"), ("cup", True, "wrong"), (None, True, "wrong"), (None, False, "unknown, rightly"),
     ("cup", False, "wrong")],
)  # fmt: skip
def test_demo_judges_recognitions_honestly(answer: str | None, known: bool, verdict: str) -> None:
    assert Recognised("synthetic:mug/2@3", "mug", answer, known).verdict == verdict
