"""Runs scripted dialogues against a ``DialogueManager`` and compares transcripts.

The checker knows nothing of how the components are reached: a *world factory* builds, for each script,
the ports (real NLU, vision and learner over Zenoh in the bridge; in-process simulations in
``dialogue.simulated``), already taught the script's ``knowledge:`` and showing its ``camera:``.

    results = run_scripts(load_scripts("corpora/dialogues/paper.yml"), factory)
    print(format_report(results))      # expected vs actual for failures, then "N passed, N failed"

Each user/show/wait turn is one event; the robot lines listed after it (in the same turn and in following
robot-only turns) must be exactly what the robot says before the next event. For asynchronous worlds the
checker waits until the expected number of lines arrived and nothing more comes for ``quiet_s``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Protocol

from dialogue.clock import OffsetClock
from dialogue.machine import DialogueManager
from dialogue.ports import Ports
from dialogue.script import CameraSource, Expected, Script, Turn, label_of

log = logging.getLogger(__name__)
AWAIT_OBJECT_S = 2.0  # no view for this long while learning: the robot waits for the object


class ScriptWorld(Protocol):
    """The robot's components as one script needs them."""

    synchronous: bool  # True when every port answers within the call (no waiting needed)

    def ports(self) -> Ports: ...

    def attach(self, manager: DialogueManager) -> None:
        """Route perception events (progress, collected views, scene changes) to ``manager``."""
        ...

    def show(self, camera: CameraSource) -> None: ...

    def close(self) -> None: ...


WorldFactory = Callable[[Script], ScriptWorld]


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


def run_script(
    script: Script, world_factory: WorldFactory, *, settle_timeout_s: float = 60.0, quiet_s: float = 0.3
) -> ScriptResult:
    """Run one dialogue; never raises for a failing dialogue (the result says what went wrong)."""
    started = time.perf_counter()
    result = ScriptResult(script)
    try:
        world = world_factory(script)
    except Exception as exc:  # a world that cannot start fails this dialogue, not the whole run
        result.problems.append(f"could not set up the components: {exc}")
        return result
    try:
        _run(script, world, result, settle_timeout_s, 0.0 if world.synchronous else quiet_s)
    except Exception as exc:
        log.exception("dialogue %r crashed", script.name)
        result.problems.append(f"crashed: {type(exc).__name__}: {exc}")
    finally:
        world.close()
        result.duration_s = time.perf_counter() - started
    return result


def run_scripts(
    scripts: Iterable[Script], world_factory: WorldFactory, **options: float
) -> list[ScriptResult]:
    return [run_script(s, world_factory, **options) for s in scripts]


def _run(script: Script, world: ScriptWorld, result: ScriptResult, settle_s: float, quiet_s: float) -> None:
    ports = world.ports()
    recorder = _Recorder(ports.speech)
    clock = OffsetClock()
    manager = DialogueManager(
        Ports(
            understanding=ports.understanding,
            perception=ports.perception,
            memory=ports.memory,
            speech=recorder,
            listener=ports.listener,
            similarity=ports.similarity,
        ),
        config=script.config(),
        clock=clock,
    )
    world.attach(manager)
    heard = 0
    for event, expected in _events(script.turns):
        if event is not None:
            result.lines.extend(_announce(event))
            if event.wait is not None:
                clock.advance(event.wait)
            if event.show is not None:
                world.show(event.show)
            if event.user is not None:
                source = "asr" if event.confidence is not None else "typed"
                manager.on_user_utterance(event.user, source, event.confidence, event.nlu)
        _settle(manager, recorder, heard + len(expected), world.synchronous, settle_s, quiet_s)
        said = recorder.said[heard:]
        heard = len(recorder.said)
        result.lines.extend(_compare(expected, said))
    _check_end(script, manager, ports, result)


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


def _settle(
    manager: DialogueManager,
    recorder: _Recorder,
    wanted: int,
    synchronous: bool,
    limit_s: float,
    quiet_s: float,
) -> None:
    """Let in-flight work finish: until the wanted number of lines came and then ``quiet_s`` of silence.

    A learning collection that has seen no view for ``AWAIT_OBJECT_S`` is waiting for the user to show
    the object, which is the script's next event: the checker goes on instead of waiting it out."""
    manager.tick()
    if synchronous:
        return
    deadline = time.monotonic() + limit_s
    last_count, last_change = len(recorder.said), time.monotonic()
    while time.monotonic() < deadline:
        manager.tick()
        now = time.monotonic()
        if len(recorder.said) != last_count:
            last_count, last_change = len(recorder.said), now
        waiting = manager.awaiting_object and now - last_change >= AWAIT_OBJECT_S
        if last_count >= wanted and now - last_change >= quiet_s and (not manager.busy or waiting):
            return
        time.sleep(0.01)


def _compare(expected: list[Expected], said: list[str]) -> list[TranscriptLine]:
    lines = []
    for i in range(max(len(expected), len(said))):
        want = expected[i] if i < len(expected) else None
        got = said[i] if i < len(said) else None
        ok = want is not None and got is not None and want.matches(got)
        lines.append(TranscriptLine("robot", want.text if want else None, got, ok))
    return lines


def _check_end(script: Script, manager: DialogueManager, ports: Ports, result: ScriptResult) -> None:
    if script.expect_knowledge is not None or script.expect_aliases is not None:
        known = ports.memory.labels()
        labels = tuple(sorted({label_of(k.label) for k in known}))
        if script.expect_knowledge is not None and labels != script.expect_knowledge:
            result.problems.append(f"knowledge: expected {list(script.expect_knowledge)}, got {list(labels)}")
        if script.expect_aliases is not None:
            aliases = {label_of(a): label_of(k.label) for k in known for a in k.aliases}
            if aliases != dict(script.expect_aliases):
                result.problems.append(f"aliases: expected {dict(script.expect_aliases)}, got {aliases}")
    if script.expect_state is not None and manager.state != script.expect_state:
        result.problems.append(f"state: expected {script.expect_state}, got {manager.state}")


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
