"""No input sequence crashes the manager: random intents, entities, time-outs, vision results and failures.

After every event the manager must have answered (or be waiting for views it asked for) and be in a
consistent state; knowledge may only disappear through a confirmed forget (of one object, or of everything).
"""

from __future__ import annotations

from dataclasses import dataclass

from dialogue_fakes import Rig
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dialogue.machine import ANSWERING, COLLECTING, STATES
from dialogue.ports import (
    CollectResult,
    CollectStatus,
    Intent,
    MemoryAnswer,
    Scene,
    SceneObject,
    Understood,
    ViewsProgress,
)

LABELS = ["mug", "cup", "apple", "laundry detergent", "shampoo", "box of cookies"]
entities = st.one_of(
    st.none(),
    st.sampled_from(LABELS),
    st.text(max_size=30),
    st.just("x" * 5000),
    st.just("..."),
)
intent_names = st.one_of(
    st.sampled_from([i.value for i in Intent]), st.sampled_from(["nlu_fallback", "", "??"])
)


@dataclass(frozen=True)
class Utterance:
    intent: str
    entity: str | None
    text: str
    asr_confidence: float | None


@dataclass(frozen=True)
class Views:
    status: CollectStatus
    count: int
    stale: bool


@dataclass(frozen=True)
class Progress:
    collected: int


@dataclass(frozen=True)
class Timeout:
    name: str


@dataclass(frozen=True)
class Advance:
    seconds: float


@dataclass(frozen=True)
class SceneChange:
    objects: int
    moving: int | None


@dataclass(frozen=True)
class Component:
    name: str
    up: bool


@dataclass(frozen=True)
class Failures:
    memory: bool
    perception: bool


@dataclass(frozen=True)
class Answer:
    label: str | None
    confidence: float


events = st.one_of(
    st.builds(
        Utterance,
        intent_names,
        entities,
        st.one_of(st.text(max_size=20), st.sampled_from(["Soda can.", "", "yes"])),
        st.one_of(st.none(), st.floats(0, 1)),
    ),
    st.builds(Views, st.sampled_from(list(CollectStatus)), st.integers(-3, 40), st.booleans()),
    st.builds(Progress, st.integers(-1, 40)),
    st.builds(Timeout, st.sampled_from(["answer", "views", "bogus"])),
    st.builds(Advance, st.floats(0, 60)),
    st.builds(SceneChange, st.integers(0, 3), st.one_of(st.none(), st.integers(0, 2))),
    st.builds(Component, st.sampled_from(["vision", "memory", "nlu", "camera", "speakers"]), st.booleans()),
    st.builds(Failures, st.booleans(), st.booleans()),
    st.builds(Answer, st.one_of(st.none(), st.sampled_from(LABELS)), st.floats(0, 1)),
)


def apply(rig: Rig, event: object) -> list[str]:
    manager = rig.manager
    before = len(rig.speech.said)
    if isinstance(event, Utterance):
        understood = Understood(Intent.parse(event.intent), 1.0, event.entity)
        source = "typed" if event.asr_confidence is None else "asr"
        return manager.on_user_utterance(event.text, source, event.asr_confidence, understood)
    if isinstance(event, Views) and rig.perception.requests:
        request_id = rig.request.request_id + (7 if event.stale else 0)
        manager.on_views_collected(CollectResult(request_id, event.status, f"v{request_id}", event.count))
    elif isinstance(event, Progress) and rig.perception.requests:
        manager.on_views_progress(ViewsProgress(rig.request.request_id, event.collected, 30))
    elif isinstance(event, Timeout):
        manager.on_timeout(event.name)
    elif isinstance(event, Advance):
        rig.advance(event.seconds)
    elif isinstance(event, SceneChange):
        rig.perception.scene_now = Scene(
            tuple(SceneObject(str(i), moving=i == event.moving) for i in range(event.objects))
        )
        manager.on_scene(rig.perception.scene_now)
    elif isinstance(event, Component):
        (manager.on_component_up if event.up else manager.on_component_down)(event.name)
    elif isinstance(event, Failures):
        rig.memory.fail, rig.perception.fail = event.memory, event.perception
    elif isinstance(event, Answer):
        rig.memory.answer = MemoryAnswer(event.label, event.confidence)
    return rig.speech.said[before:]


def check_consistent(rig: Rig) -> None:
    manager = rig.manager
    assert manager.state in STATES
    assert manager.busy == (manager.state in COLLECTING)
    assert manager.timers.armed("views") == manager.busy
    if manager.state in ANSWERING:
        assert manager.timers.armed("answer")
    if manager.state == "idle":
        assert manager.timers.names() == [] and manager.label is None


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(events, max_size=40), st.sets(st.sampled_from(LABELS), max_size=3))
def test_random_events_never_break_the_manager(sequence: list[object], taught: set[str]) -> None:
    rig = Rig()
    rig.teach(*sorted(taught))
    for event in sequence:
        state_before = rig.manager.state
        known_before = set(rig.memory.known)
        fail_before = rig.memory.fail
        said = apply(rig, event)
        if isinstance(event, Utterance):
            assert said or rig.manager.busy, f"no answer to {event} in {state_before}"
        lost = known_before - set(rig.memory.known)
        if lost and not fail_before:
            assert isinstance(event, Utterance) and Intent.parse(event.intent) == Intent.CONFIRM
            assert (state_before, len(lost)) in {
                ("confirming_forget", 1),
                ("confirming_forget_all", len(known_before)),
            }
        check_consistent(rig)
