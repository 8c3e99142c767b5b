"""Runs scripted dialogues against a dialogue manager and compares transcripts.

The checker knows nothing of how the components are reached: a *world factory* builds, for each
script, either

* a ``ScriptRobot``: a running dialogue manager the checker talks to (the bridge's: the real
  dialogue node on Zenoh, with the real NLU, vision and learner), or
* a ``ScriptWorld``: ports (in-process simulations in ``dialogue.simulated``), on which the checker
  runs a manager itself, on the same ``dialogue.loop.EventLoop`` the dialogue node runs.

Either way the world is already taught the script's ``knowledge:`` and shows its ``camera:``.

    results = run_scripts(load_scripts("corpora/dialogues/paper.yml"), factory)
    print(format_report(results))      # expected vs actual for failures, then "N passed, N failed"

Each user/show/wait turn is one event; the robot lines listed after it (in the same turn and in following
robot-only turns) must be exactly what the robot says before the next event. After each event the checker
waits until the robot is idle (``EventLoop.wait_idle``: nothing queued or running, no collection in flight).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace
from typing import Protocol

from dialogue.clock import OffsetClock
from dialogue.loop import AWAIT_OBJECT_S, EventLoop
from dialogue.machine import DialogueManager
from dialogue.ports import KnownLabel, Ports, Understood
from dialogue.script import CameraSource, Expected, Script, Turn, label_of

log = logging.getLogger(__name__)


class ScriptWorld(Protocol):
    """The robot's components as one script needs them, as ports the checker runs a manager on."""

    synchronous: bool  # True when every port answers within the call (a pending collection waits for a show)

    def ports(self) -> Ports: ...

    def attach(self, manager: DialogueManager) -> None:
        """Route perception events (progress, collected views, scene changes) to ``manager``."""
        ...

    def show(self, camera: CameraSource) -> None: ...

    def close(self) -> None: ...


class ScriptRobot(Protocol):
    """A running dialogue manager, as one script talks to it."""

    said: list[str]  # every line the robot said, in order

    @property
    def state(self) -> str: ...

    def hear(self, text: str, source: str, confidence: float | None, understood: Understood | None) -> None:
        """The user says ``text`` (``understood``: the NLU result the script forces)."""
        ...

    def advance(self, seconds: float) -> None:
        """Time passes: the manager's clock moves ahead and what became due fires."""
        ...

    def show(self, camera: CameraSource) -> None: ...

    def settle(self, timeout_s: float, lines: int) -> bool:
        """Wait until the robot is idle; ``lines``: how many lines the script expects by then."""
        ...

    def known(self) -> list[KnownLabel]: ...

    def close(self) -> None: ...


WorldFactory = Callable[[Script], "ScriptWorld | ScriptRobot"]


@dataclass(frozen=True)
class TranscriptLine:
    speaker: str  # "user", "robot", "show" or "wait"
    expected: str | None
    actual: str | None
    ok: bool = True


@dataclass
class ScriptResult:
    script: Script
    lines: list[TranscriptLine] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    duration_s: float = 0.0

    @property
    def passed(self) -> bool:
        return not self.problems and all(line.ok for line in self.lines)


@dataclass
class _Recorder:
    """Wraps the world's speech port: records every sentence and passes it on."""

    inner: object
    said: list[str] = field(default_factory=list)

    def say(self, text: str) -> None:
        self.said.append(text)
        say = getattr(self.inner, "say", None)
        if say is not None:
            say(text)


class InProcessRobot:
    """A ``ScriptRobot`` made of a ``ScriptWorld``'s ports: a manager on an event loop of its own."""

    def __init__(self, world: ScriptWorld, script: Script) -> None:
        self.world = world
        ports = world.ports()
        self.recorder = _Recorder(ports.speech)
        self.said = self.recorder.said
        self.clock = OffsetClock()
        self.memory = ports.memory
        self.manager = DialogueManager(
            replace(ports, speech=self.recorder),
            config=script.config(),
            clock=self.clock,
        )
        world.attach(self.manager)
        self.loop = EventLoop(self.manager, name="checker:events")

    @property
    def state(self) -> str:
        return str(self.manager.state)

    def hear(self, text: str, source: str, confidence: float | None, understood: Understood | None) -> None:
        self.loop.post(self.manager.on_user_utterance, text, source, confidence, understood)

    def advance(self, seconds: float) -> None:
        self.loop.post(self.clock.advance, seconds)
        self.loop.post(self.manager.tick)

    def show(self, camera: CameraSource) -> None:
        self.loop.call(self.world.show, camera)  # a scene change is an event of the manager's

    def settle(self, timeout_s: float, lines: int) -> bool:
        # Ports that answer within the call: a collection still pending waits for the next showing.
        await_object_s = 0.0 if getattr(self.world, "synchronous", False) else AWAIT_OBJECT_S
        return self.loop.wait_idle(
            timeout_s, expected=lambda: len(self.said) >= lines, await_object_s=await_object_s
        )

    def known(self) -> list[KnownLabel]:
        return self.memory.labels()

    def close(self) -> None:
        self.loop.close()
        self.world.close()


def run_script(
    script: Script, world_factory: WorldFactory, *, settle_timeout_s: float = 60.0
) -> ScriptResult:
    """Run one dialogue; never raises for a failing dialogue (the result says what went wrong)."""
    started = time.perf_counter()
    result = ScriptResult(script)
    try:
        world = world_factory(script)
        robot = _robot(world, script)
    except Exception as exc:  # a world that cannot start fails this dialogue, not the whole run
        result.problems.append(f"could not set up the components: {exc}")
        return result
    try:
        _run(script, robot, result, settle_timeout_s)
    except Exception as exc:
        log.exception("dialogue %r crashed", script.name)
        result.problems.append(f"crashed: {type(exc).__name__}: {exc}")
    finally:
        robot.close()
        result.duration_s = time.perf_counter() - started
    return result


def _robot(world: ScriptWorld | ScriptRobot, script: Script) -> ScriptRobot:
    """A world that runs its own manager is talked to; one that only gives ports gets a manager here."""
    if hasattr(world, "hear"):
        return world  # type: ignore[return-value]
    return InProcessRobot(world, script)


def run_scripts(
    scripts: Iterable[Script], world_factory: WorldFactory, **options: float
) -> list[ScriptResult]:
    return [run_script(s, world_factory, **options) for s in scripts]


def _run(script: Script, robot: ScriptRobot, result: ScriptResult, settle_s: float) -> None:
    heard = 0
    for event, expected in _events(script.turns):
        if event is not None:
            result.lines.extend(_announce(event))
            if event.wait is not None:
                robot.advance(event.wait)
            if event.show is not None:
                robot.show(event.show)
            if event.user is not None:
                source = "asr" if event.confidence is not None else "typed"
                robot.hear(event.user, source, event.confidence, event.nlu)
        if not robot.settle(settle_s, heard + len(expected)):
            log.warning("dialogue %r: the robot was still busy after %.0f s", script.name, settle_s)
        said = robot.said[heard:]
        heard = len(robot.said)
        result.lines.extend(_compare(expected, said))
    _check_end(script, robot, result)


def _events(turns: tuple[Turn, ...]) -> list[tuple[Turn | None, list[Expected]]]:
    """Group turns into events and the robot lines expected after each; a leading group has no event."""
    groups: list[tuple[Turn | None, list[Expected]]] = [(None, [])]
    for turn in turns:
        if not turn.continues:
            groups.append((turn, []))
        groups[-1][1].extend(turn.robot)
    return groups if groups[0][1] else groups[1:]


def _announce(turn: Turn) -> list[TranscriptLine]:
    lines = []
    if turn.wait is not None:
        lines.append(TranscriptLine("wait", f"{turn.wait:g} s", f"{turn.wait:g} s"))
    if turn.show is not None:
        lines.append(TranscriptLine("show", str(turn.show), str(turn.show)))
    if turn.user is not None:
        lines.append(TranscriptLine("user", turn.user, turn.user))
    return lines


def _compare(expected: list[Expected], said: list[str]) -> list[TranscriptLine]:
    lines = []
    for i in range(max(len(expected), len(said))):
        want = expected[i] if i < len(expected) else None
        got = said[i] if i < len(said) else None
        ok = want is not None and got is not None and want.matches(got)
        lines.append(TranscriptLine("robot", want.text if want else None, got, ok))
    return lines


def _check_end(script: Script, robot: ScriptRobot, result: ScriptResult) -> None:
    if script.expect_knowledge is not None or script.expect_aliases is not None:
        known = robot.known()
        labels = tuple(sorted({label_of(k.label) for k in known}))
        if script.expect_knowledge is not None and labels != script.expect_knowledge:
            result.problems.append(f"knowledge: expected {list(script.expect_knowledge)}, got {list(labels)}")
        if script.expect_aliases is not None:
            aliases = {label_of(a): label_of(k.label) for k in known for a in k.aliases}
            if aliases != dict(script.expect_aliases):
                result.problems.append(f"aliases: expected {dict(script.expect_aliases)}, got {aliases}")
    if script.expect_state is not None and robot.state != script.expect_state:
        result.problems.append(f"state: expected {script.expect_state}, got {robot.state}")


def format_result(result: ScriptResult) -> str:
    """One line for a pass; for a failure the transcript with expected vs actual robot lines."""
    status = "PASSED" if result.passed else "FAILED"
    head = f"{result.script.path}::{result.script.name} {status} ({result.duration_s * 1000:.0f} ms)"
    if result.passed:
        return head
    out = [head]
    for line in result.lines:
        if line.speaker != "robot":
            out.append(f"    {line.speaker:>5}: {line.actual}")
        elif line.ok:
            out.append(f"    robot: {line.actual}")
        else:
            out.append(f"  ! robot: expected {_show(line.expected)}")
            out.append(f"  !        actual   {_show(line.actual)}")
    out.extend(f"  ! {problem}" for problem in result.problems)
    return "\n".join(out)


def _show(text: str | None) -> str:
    return "(nothing)" if text is None else repr(text)


def format_summary(results: list[ScriptResult]) -> str:
    """The pytest-style closing line."""
    passed = sum(r.passed for r in results)
    return f"{passed} passed, {len(results) - passed} failed"


def format_report(results: list[ScriptResult]) -> str:
    return "\n".join([*(format_result(r) for r in results), format_summary(results)])
