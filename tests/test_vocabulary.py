"""Shared words have one owner: the libraries keep literal copies only where they may not import it."""

from __future__ import annotations

from pathlib import Path

import pytest

from dialogue.ports import Intent
from dialogue.script import CameraSource, ScriptError, load_scripts
from nlu import INTENTS
from vision.sources import SCHEMES
from vision.sources.base import SourceError
from vision.sources.spec import SCHEME_NAMES, canonical

CORPUS = Path(__file__).resolve().parent.parent / "corpora" / "dialogues"


def test_dialogue_knows_exactly_the_intents_the_nlu_emits() -> None:
    assert sorted(i.value for i in Intent) == sorted(INTENTS)


# The camera-spec grammar is vision's (vision.sources.spec); dialogue's script reader keeps the subset a
# script may name, which must read every spec exactly as vision does.
CAMERA_SPECS = [
    "synthetic:mug",
    "synthetic:Box of Cookies/2@3",
    "synthetic:laundry_detergent@4",
    "synthetic:empty",
    "synthetic:empty@2",
    "synthetic:soda_can/3",
    " synthetic:apple/1@1 ",
    "pcd:../shared/data/pcl/table_scene_mug_stereo_textured.pcd",
    "replay:corpora/recordings/x.mcap",
]
BAD_SYNTHETIC = [
    "synthetic:Mug!",
    "synthetic:mug/0",
    "synthetic:mug@0",
    "synthetic:",
    "synthetic:/2",
    "synthetic:a/b",
]


def _corpus_specs() -> list[str]:
    specs: set[str] = set()
    for path in sorted(CORPUS.glob("*.yml")):
        for script in load_scripts(path):
            specs.update(str(s) for s in (script.camera, *(k.source for k in script.knowledge)))
            specs.update(str(t.show) for t in script.turns if t.show is not None)
    return sorted(specs)


def test_dialogue_reads_camera_specs_as_vision_does() -> None:
    corpus = _corpus_specs()
    assert any(s.startswith("synthetic:") for s in corpus)
    for spec in [*CAMERA_SPECS, *corpus]:
        assert str(CameraSource.parse(spec, "here")) == canonical(spec), spec
        assert CameraSource.parse(spec, "here").kind in SCHEME_NAMES


def test_dialogue_refuses_the_synthetic_specs_vision_refuses() -> None:
    for spec in BAD_SYNTHETIC:
        with pytest.raises(SourceError):
            canonical(spec)
        with pytest.raises(ScriptError):
            CameraSource.parse(spec, "here")


def test_every_scheme_of_the_grammar_has_an_opener() -> None:
    assert tuple(SCHEMES) == SCHEME_NAMES
