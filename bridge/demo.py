"""The demo: a teacher teaches the robot a few objects and checks it recognises them from new views.

The teacher is a scripted person who answers truthfully about what the camera shows: it names an
object the robot does not know, says "Yes." to a right answer and corrects a wrong one ("No, it's
laundry detergent."). Its next line depends on the dialogue state, so the conversation holds
whatever the learner answers. It runs the real dialogue node against the real components (camera,
vision, NLU, memory) over Zenoh, exactly as ``test-dialogues`` does: the teacher speaks on
``speech/in`` and waits for the node's idle signal before answering.
"""

from __future__ import annotations

import dataclasses
import io
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zenoh
from PIL import Image

from bridge import protocol
from bridge.ports import CollectedViews
from bridge.recording import SessionRecorder
from bridge.world import ROBOT, RobotService, ScriptedRobot
from dialogue import machine
from dialogue.machine import DialogueManager
from dialogue.ports import KnownLabel, LabelSimilarity, Memory, MemoryAnswer, Ports, Speech
from dialogue.script import CameraSource, Script
from dialogue.templates import with_article
from vision.sources.spec import SyntheticSpec

log = logging.getLogger(__name__)
MAX_EXCHANGES = 8
FINISHED = "I finished learning the "
SETTLE_TIMEOUT_S = 90.0


@dataclass(frozen=True)
class Step:
    showing: SyntheticSpec  # corpus category, instance and session
    opening: str  # what the teacher says first: "This is a ..." (teach) or "What is this?" (ask)


DEFAULT_PLAN = (
    Step(SyntheticSpec("mug"), "What is this?"),  # nothing known yet: the robot asks what it is
    Step(SyntheticSpec("banana"), "This is a banana."),
    Step(SyntheticSpec("shampoo"), "This is a shampoo."),
    Step(SyntheticSpec("mug", 2, 3), "What is this?"),  # another mug, another table and light
    Step(SyntheticSpec("banana", 2, 4), "What is this?"),
    Step(SyntheticSpec("shampoo", 2, 2), "What is this?"),
    Step(SyntheticSpec("laundry_detergent"), "What is this?"),  # new: mistaken for a known one, corrected
    Step(SyntheticSpec("laundry_detergent", 2, 3), "What is this?"),
)

# The shipped recording's session (corpora/recordings): three objects taught — the third after the
# robot mistook it for the first and was corrected — then each asked about from another view.
THREE_PLAN = (
    Step(SyntheticSpec("mug"), "This is a mug."),
    Step(SyntheticSpec("banana"), "This is a banana."),
    Step(SyntheticSpec("cup"), "What is this?"),
    Step(SyntheticSpec("mug", 2, 3), "What is this?"),
    Step(SyntheticSpec("banana", 2, 4), "What is this?"),
    Step(SyntheticSpec("cup", 1, 2), "What is this?"),
)
PLANS = {"tour": DEFAULT_PLAN, "three": THREE_PLAN}


@dataclass
class Line:
    speaker: str
    text: str
    at_s: float


@dataclass(frozen=True)
class Recognised:
    """One "What is this?": what was shown, the robot's answer (None: "I don't know this object")."""

    scene: str
    truth: str
    answer: str | None
    known: bool  # whether the robot had been taught this object before

    @property
    def verdict(self) -> str:
        if self.answer == self.truth:
            return "right"
        return "wrong" if self.known or self.answer is not None else "unknown, rightly"


@dataclass
class DemoReport:
    lines: list[Line] = field(default_factory=list)
    recognitions: list[Recognised] = field(default_factory=list)
    knowledge: list[dict[str, object]] = field(default_factory=list)
    previews: dict[str, list[bytes]] = field(default_factory=dict)
    duration_s: float = 0.0  # the conversation, from the first showing to the last answer
    wall_s: float = 0.0  # the whole command, start-up included (set by the CLI verb)

    @property
    def learn_episodes(self) -> list[tuple[str, float]]:
        """(label, seconds) from the user's "Yes." to the robot's "I finished learning the ..."."""
        episodes, yes_at = [], None
        for line in self.lines:
            if line.speaker == "user":
                yes_at = line.at_s if line.text == "Yes." else None
            elif line.speaker == "robot" and yes_at is not None and line.text.startswith(FINISHED):
                episodes.append((line.text.removeprefix(FINISHED).rstrip("."), line.at_s - yes_at))
                yes_at = None
        return episodes


class _Voice:
    """The robot's Speech port for the demo: keeps the transcript, then publishes on speech/out."""

    def __init__(self, inner: Speech, report: DemoReport, started: float) -> None:
        self.inner = inner
        self.report = report
        self.started = started

    def say(self, text: str) -> None:
        self.report.lines.append(Line("robot", text, time.perf_counter() - self.started))
        self.inner.say(text)


class _RecordingMemory:
    """The memory port, also keeping the crops each label was learned from (for the summary)."""

    def __init__(self, inner: Memory, report: DemoReport) -> None:
        self.inner = inner
        self.report = report

    def learn(self, label: str, views: Sequence[object]) -> None:
        self.inner.learn(label, views)
        strips = [v.preview_png for v in views if isinstance(v, CollectedViews) and v.preview_png]
        self.report.previews.setdefault(label, []).extend(strips)

    def recognize(self, views: object) -> MemoryAnswer:
        return self.inner.recognize(views)

    def forget(self, label: str) -> bool:
        return self.inner.forget(label)

    def labels(self) -> list[KnownLabel]:
        return self.inner.labels()

    def alias(self, alias: str, label: str) -> None:
        self.inner.alias(alias, label)


def run_demo(
    service: RobotService,
    similarity: LabelSimilarity | None,
    plan: Sequence[Step],
    record: Path | None = None,
) -> DemoReport:
    """Play ``plan``; with ``record``, the session (frames, utterances, states) goes into that MCAP file."""
    if similarity is not None:
        similarity.similarity("mug", "cup")  # loads the embedding model now, not in the first answer
    report = DemoReport()
    recorder = SessionRecorder(service.client, ROBOT, record) if record is not None else None
    try:
        _run_plan(service, similarity, plan, report, recorder)
    finally:
        if recorder is not None:
            recorder.close()
    return report


def _run_plan(
    service: RobotService,
    similarity: LabelSimilarity | None,
    plan: Sequence[Step],
    report: DemoReport,
    recorder: SessionRecorder | None = None,
) -> None:
    started = time.perf_counter()

    def reporting(ports: Ports) -> Ports:  # the dialogue node's ports, with a memory and a voice that report
        return dataclasses.replace(
            ports,
            memory=_RecordingMemory(ports.memory, report),
            speech=_Voice(ports.speech, report, started),
        )

    robot = ScriptedRobot(
        service, Script(name="demo", turns=()), similarity, previews=True, ports_hook=reporting
    )
    teacher = _Teacher(service.client.declare_publisher(protocol.key(ROBOT, protocol.SPEECH_IN)))
    try:
        for step in plan:
            _play(step, robot, teacher, report, started, recorder)
        report.knowledge = [
            {"label": k.label, "aliases": list(k.aliases), "views": k.views} for k in robot.known()
        ]
    finally:
        teacher.publisher.undeclare()
        robot.close()
    report.duration_s = time.perf_counter() - started


@dataclass
class _Teacher:
    """The teacher's voice: typed input on ``speech/in``, which the dialogue node hears (and a
    recording of the session holds, so that a replay can say it again)."""

    publisher: zenoh.Publisher
    said: int = 0

    def say(self, text: str) -> None:
        self.publisher.put(protocol.SpeechIn(text, stamp=time.time()).encode())
        self.said += 1


def _play(
    step: Step,
    robot: ScriptedRobot,
    teacher: _Teacher,
    report: DemoReport,
    started: float,
    recorder: SessionRecorder | None = None,
) -> None:
    showing, scene, truth = step.showing, str(step.showing), _label(step.showing)
    robot.show(CameraSource("synthetic", showing.category, showing.instance, showing.session))
    report.lines.append(Line("show", scene, time.perf_counter() - started))
    utterance: str | None = step.opening
    asked = step.opening == "What is this?"
    known = any(k.label == truth for k in robot.known())
    manager = robot.manager
    for _ in range(MAX_EXCHANGES):
        if utterance is None:
            return
        report.lines.append(Line("user", utterance, time.perf_counter() - started))
        # A recording must hold the robot's lines before the answer to them (see SessionRecorder).
        if recorder is not None and not recorder.wait_noted(protocol.SPEECH_OUT, robot.node.said, 5.0):
            log.warning("the recorder has not heard all the robot said")
        teacher.say(utterance)
        # Until the robot has heard it and finished collecting views and saying all it will say.
        if not robot.node.wait_idle(SETTLE_TIMEOUT_S, heard=teacher.said):
            log.warning("the robot was still busy after %.0f s", SETTLE_TIMEOUT_S)
        if asked and manager.state in (machine.AWAITING_FEEDBACK, machine.ASKING_NAME):
            report.recognitions.append(Recognised(scene, truth, manager.recognised, known))
            asked = False
        utterance = _answer(manager, truth)


def _label(showing: SyntheticSpec) -> str:
    """What the teacher calls the object shown: its category's words (``laundry detergent``)."""
    return showing.category.replace("_", " ")


def _answer(manager: DialogueManager, truth: str) -> str | None:
    """What a truthful teacher says next, given the state the robot is in."""
    state = manager.state
    if state == machine.AWAITING_FEEDBACK:
        return "Yes." if manager.recognised == truth else f"No, it's {with_article(truth)}."
    if state == machine.ASKING_NAME:
        return f"It's {with_article(truth)}."
    if state == machine.CONFIRMING_LABEL:
        return "Yes." if manager.label == truth else "No."
    if state == machine.CONFIRMING_ALIAS:
        return "No."
    if state == machine.DOUBTING_NAME:  # "Is it really a banana?": the taught name is the truth
        return "Yes."
    return None


def format_transcript(report: DemoReport) -> str:
    out = []
    for line in report.lines:
        if line.speaker == "show":
            out.append(f"[{line.at_s:6.1f} s] -- the teacher shows {line.text}")
        else:
            out.append(f"[{line.at_s:6.1f} s] {line.speaker:>5}: {line.text}")
    out.append("")
    for r in report.recognitions:
        out.append(f"  shown {r.scene:34} ({r.truth}): {r.answer or 'unknown':18} {r.verdict}")
    known = [r for r in report.recognitions if r.known]
    right = sum(r.answer == r.truth for r in known)
    out.append(f"recognised {right} of {len(known)} known objects shown again from other views and sessions")
    out.append("knowledge: " + ", ".join(f"{k['label']} ({k['views']} views)" for k in report.knowledge))
    episodes = report.learn_episodes
    if episodes:
        times = ", ".join(f"{label} {seconds:.1f} s" for label, seconds in episodes)
        mean = sum(seconds for _, seconds in episodes) / len(episodes)
        out.append(f'learning, "Yes." to "I finished learning": {times} (mean {mean:.1f} s)')
    if report.wall_s:
        startup = report.wall_s - report.duration_s
        out.append(
            f"demo took {report.wall_s:.1f} s: {startup:.1f} s starting the robot, "
            f"{report.duration_s:.1f} s of conversation"
        )
    else:
        out.append(f"the conversation took {report.duration_s:.1f} s")
    return "\n".join(out)


def write_summary(report: DemoReport, path: Path) -> None:
    """A page to read: each learned label with its size and crops, each "What is this?" with its
    verdict, the counts in the title."""
    from gwr.plots import Check, LearnedRow, plot_learned

    knowledge = {str(k["label"]): k for k in report.knowledge}
    rows = [
        LearnedRow(
            label,
            tuple(str(a) for a in knowledge.get(label, {}).get("aliases", ())),  # type: ignore[attr-defined]
            int(knowledge.get(label, {}).get("views", 0)),  # type: ignore[call-overload]
            [np.asarray(Image.open(io.BytesIO(png)).convert("RGB")) for png in strips],
        )
        for label, strips in report.previews.items()
    ]
    checks = [Check(r.scene, r.truth, r.answer, r.verdict) for r in report.recognitions]
    plot_learned(rows, checks, path, "What the robot learned in the demo")
