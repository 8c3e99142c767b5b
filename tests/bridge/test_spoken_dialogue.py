"""A spoken conversation without a microphone: espeak-ng speech through VAD and ASR to the dialogue.

The same path as ``chat --speech`` (SpokenInput → io node → speech/in with source "asr" and the
recogniser's confidence → dialogue node), with a WAV file in place of the microphone.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bridge.node import wait_alive
from bridge.nodes.dialogue import DialogueNode
from bridge.nodes.io import ConversationNode
from bridge.nodes.memory import MemoryNode
from bridge.nodes.nlu import NLUNode
from bridge.speech.asr import SpeechRecognizer
from bridge.speech.audio import WavSource, read_wav, write_wav
from bridge.speech.evaluation import synthesise_utterance
from bridge.speech.session import SpokenInput, teaching_grammar
from bridge.world import open_loopback_pair
from nlu import NLUConfig

pytestmark = pytest.mark.skipif(
    not (shutil.which("espeak-ng") and shutil.which("sox")), reason="espeak-ng and sox are needed to speak"
)
ROBOT = "spoken"


class Transcript:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def say(self, text: str) -> None:
        self.lines.append(text)


def spoken_session(utterances: list[str], tmp_path: Path) -> Path:
    """One WAV with the utterances one after another, as a microphone would hear them."""
    pcm = b"".join(
        read_wav(synthesise_utterance(text, tmp_path / f"u{i}.wav", seed=i))
        for i, text in enumerate(utterances)
    )
    path = tmp_path / "session.wav"
    write_wav(path, pcm)
    return path


def robot_lines(utterances: list[str], tmp_path: Path) -> list[str]:
    """What the robot says to the spoken utterances, through NLU, memory and dialogue nodes."""
    wav = spoken_session(utterances, tmp_path)
    robot = Transcript()
    recognizer = SpeechRecognizer(teaching_grammar())
    with open_loopback_pair() as (server, client):
        nodes = [
            NLUNode(server, ROBOT, config=NLUConfig(backend="builtin")),
            MemoryNode(server, ROBOT, path=tmp_path / "memory.sqlite"),
            DialogueNode(server, ROBOT),
        ]
        for node in nodes:
            node.start()
        for name in ("nlu", "memory", "dialogue"):
            assert wait_alive(client, ROBOT, name, timeout=60)
        user = ConversationNode(client, ROBOT, source=SpokenInput(WavSource(wav), recognizer), voice=robot)
        user.start()
        finished = user.finished.wait(timeout=120)
        user.close()
        for node in reversed(nodes):
            node.close()
    assert finished
    return robot.lines


def test_spoken_teaching_turns_reach_the_dialogue(tmp_path: Path) -> None:
    lines = robot_lines(["hello there", "what objects do you know"], tmp_path)
    assert lines[0].startswith("Hello!")
    assert lines[1] == "I don't know any objects yet."


def test_out_of_grammar_speech_is_asked_again(tmp_path: Path) -> None:
    """The pangram is forced onto a grammar sentence; its low confidence makes the robot ask to repeat."""
    lines = robot_lines(["hello", "the quick brown fox jumps over the lazy dog"], tmp_path)
    assert lines[0].startswith("Hello!")
    assert lines[1].startswith("Sorry, I didn't catch that.")
