"""The dialogue manager: the robot's central hub (Part et al., Sec. III-A), run by ``transitions`` from the
table in ``dialogue.table``.

The manager is synchronous and event-driven. Its owner feeds it events (``on_user_utterance``,
``on_views_progress``, ``on_views_collected``, ``on_scene``, ``tick``/``on_timeout``, ``on_component_down``/
``on_component_up``). Each is one trigger of a queued ``transitions`` machine: handled to completion under a
lock, and an event raised while another is being handled (a port answering synchronously from inside a call)
is queued by the machine and handled right after. It never raises to its caller: the machine's
``on_exception`` answers a failing port with a polite sentence and fires ``abort`` back to ``idle``, with the
memory untouched.

The callbacks the table names are methods of the manager, in three kinds, one module each:
*interpreters* (``dialogue.interpreters``) turn an owner's event into the table's trigger (NLU, recognition,
which timer), *conditions* (``dialogue.conditions``) only read, and *actions* (here) store what an event
brought (``before``) or start what comes next (``after``). What the robot says is mostly the rows' ``say=``.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

from transitions import EventData, Machine
from transitions.extensions.states import Tags, add_state_features

from dialogue.clock import Clock, Timers
from dialogue.conditions import Conditions
from dialogue.config import DialogueConfig
from dialogue.episode import Episode
from dialogue.interpreters import Interpreters
from dialogue.labels import canonical, clean_label
from dialogue.ports import (
    CollectPurpose,
    CollectResult,
    KnownLabel,
    PortError,
    Ports,
    Scene,
    StateChange,
    Understood,
    ViewsProgress,
)
from dialogue.states import (
    ABORT,
    ANSWERING,
    ASKING_NAME,
    AWAITING_FEEDBACK,
    CHOOSING_OBJECT,
    COLLECTED,
    COLLECTING,
    COMPONENT_CHANGED,
    CONFIRMING_ALIAS,
    CONFIRMING_FORGET,
    CONFIRMING_FORGET_ALL,
    CONFIRMING_LABEL,
    DOUBTING_NAME,
    HEARD,
    IDLE,
    LEARNING,
    OBJECT_CHOSEN,
    OBJECT_LOST,
    PROGRESSED,
    QUESTIONS,
    RECOGNISING,
    STATES,
    TICKED,
    TIMER_DUE,
    VIEWS_AMBIGUOUS,
    VIEWS_PROGRESS,
    state_specs,
)
from dialogue.table import INPUTS, QUESTION_PROMPTS, TRANSITIONS, UNEXPECTED, SayingTransition
from dialogue.templates import Templates, spoken_list

__all__ = [
    "ANSWERING", "ASKING_NAME", "AWAITING_FEEDBACK", "CHOOSING_OBJECT", "COLLECTING", "CONFIRMING_ALIAS",
    "CONFIRMING_FORGET", "CONFIRMING_FORGET_ALL", "CONFIRMING_LABEL", "DOUBTING_NAME", "IDLE", "LEARNING",
    "OBJECT_LOST", "QUESTIONS", "RECOGNISING", "STATES", "TRANSITIONS", "DialogueManager", "clean_label",
]  # fmt: skip

log = logging.getLogger(__name__)

MAX_TRANSCRIPT = 1000


@add_state_features(Tags)
class _Machine(Machine):
    """A queued machine over tagged states whose rows may say something (``say=``)."""

    transition_cls = SayingTransition


class DialogueManager(Interpreters, Conditions):
    """Decides what the robot does and says; see the module docstring for the event contract."""

    def __init__(
        self,
        ports: Ports,
        config: DialogueConfig | None = None,
        templates: Templates | None = None,
        clock: Clock = time.monotonic,
    ) -> None:
        self.ports = ports
        self.config = config or DialogueConfig()
        self.templates = templates or Templates.load(self.config.templates)
        self.clock = clock
        self.timers = Timers(clock)
        self.episode = Episode()
        self.down = set()
        self.spoken = []
        self._lock = threading.RLock()
        self._handling = False  # an owner's event is being handled (queued follow-ups included)
        self._request_seq = 0
        self._request = None
        self._request_progressed = False  # the collection in flight has reported a view
        self._scene = None
        self._misunderstandings = 0
        self._answer_timeout_s = self.config.answer_timeout_s
        self._machine = _Machine(
            model=self,
            states=state_specs(),
            transitions=TRANSITIONS + INPUTS,
            initial=IDLE,
            send_event=True,
            auto_transitions=False,
            queued=True,
            prepare_event="_begin_event",
            after_state_change="_after_state_change",
            finalize_event="_end_event",
            on_exception="_on_error",
        )

    # --- events (the public contract) -------------------------------------------------------------------

    def on_user_utterance(
        self,
        text: str,
        source: str = "typed",
        confidence: float | None = None,
        understood: Understood | None = None,
    ) -> list[str]:
        """Handle what the user said; returns the sentences said while handling it (also sent to Speech).

        ``understood`` skips the NLU port (a scripted dialogue forcing the NLU result, or a bridge that
        parsed already). ``confidence`` is the speech recogniser's, for ``source="asr"``.
        """
        return self._run(HEARD, text=text, source=source, confidence=confidence, understood=understood)

    def on_views_progress(self, progress: ViewsProgress) -> None:
        self._run(PROGRESSED, progress=progress)

    def on_views_collected(self, result: CollectResult) -> None:
        self._run(COLLECTED, result=result)

    def on_scene(self, scene: Scene) -> None:
        """Perception saw the scene change; lets a choice between several objects resolve by itself."""
        if scene.focus is not None:
            self._run(OBJECT_CHOSEN)

    def on_timeout(self, name: str) -> None:
        """Fire the armed timer ``name`` ("answer" or "views") now; a timer not armed is ignored."""
        self._run(TIMER_DUE, name=name)

    def tick(self) -> None:
        """Fire every timer whose deadline has passed on the manager's clock."""
        self._run(TICKED)

    def on_component_down(self, name: str) -> None:
        self._run(COMPONENT_CHANGED, name=name, up=False)

    def on_component_up(self, name: str) -> None:
        self._run(COMPONENT_CHANGED, name=name, up=True)

    @property
    def busy(self) -> bool:
        """True while a view collection is in flight (its completion will come back as an event) or an
        event is being handled (e.g. the views just came and the memory is recognising them)."""
        return self._request is not None or self._handling

    @property
    def awaiting_object(self) -> bool:
        """True while learning waits for the user to show the object: a collection without a view yet."""
        request = self._request
        return (
            request is not None and request.purpose == CollectPurpose.LEARN and not self._request_progressed
        )

    @property
    def label(self) -> str | None:
        return self.episode.label

    @property
    def recognised(self) -> str | None:
        return self.episode.recognised

    def next_deadline(self) -> float | None:
        return self.timers.next_deadline()

    def snapshot(self) -> StateChange:
        return self._change(self.state, "snapshot")

    def _run(self, trigger: str, **kwargs: Any) -> list[str]:
        """Hand one event to the machine; from outside, wait for it and everything it queued."""
        with self._lock:
            if self._handling:  # called back from inside a port: the machine queues it
                self.trigger(trigger, **kwargs)
                return []
            start = len(self.spoken)
            self._handling = True
            try:
                self.trigger(trigger, **kwargs)
            finally:
                self._handling = False
            said = self.spoken[start:]
            del self.spoken[: max(0, len(self.spoken) - MAX_TRANSCRIPT)]
            return said

    # --- the machine's own callbacks --------------------------------------------------------------------

    def _begin_event(self, event: EventData) -> None:
        self._scene = None  # every event looks at the table afresh

    def _end_event(self, event: EventData) -> None:
        if self.state == IDLE:
            self.episode = Episode()  # nothing stays pending in idle (e.g. "forget the kettle")

    def _after_state_change(self, event: EventData) -> None:
        if event.transition is None or event.transition.dest is None:
            return
        previous = event.transition.source
        state: Any = self._machine.get_state(self.state)  # a Tags state: ``is_<tag>``
        if not state.is_awaits_answer:
            self.timers.disarm("answer")
        elif previous != self.state:
            self.timers.arm("answer", self._answer_timeout_s)
        if not state.is_collecting:
            self._cancel_collect()
        self._publish(self._change(previous, event.event.name))

    def _on_error(self, event: EventData) -> None:
        """Any failure is answered and ends the episode; the memory is only changed by completed calls."""
        error = event.error
        if isinstance(error, PortError):
            log.warning("port failed: %s", error)
            self._say("component_unavailable", component=error.component)
        else:
            log.error("dialogue manager error in state %s", self.state, exc_info=error)
            self._say("internal_error")
        self._cancel_collect()
        self.trigger(ABORT)

    # --- actions (named in the table) -------------------------------------------------------------------

    def count_attempt(self, event: EventData) -> None:
        self.episode.name_attempts = self._attempts(event)

    def take_name(self, event: EventData) -> None:
        self.episode.take_name(event.kwargs.get("label"))

    def take_forget_label(self, event: EventData) -> None:
        self.episode.label = canonical(self._named(event), self._known())

    def take_similar(self, event: EventData) -> None:
        self.episode.known_match = self._similar_known(self.episode.label)

    def take_recognised(self, event: EventData) -> None:
        assert self.episode.recognition is not None
        self.episode.recognised = self.episode.recognition.label

    def take_look_alike(self, event: EventData) -> None:
        self.episode.known_match = self._look_alike()

    def reject_recognised(self, event: EventData) -> None:
        self.episode.reject_recognised()

    def reject_match(self, event: EventData) -> None:
        """ "No, a cup is not the mug": the views taught as cup are not doubted for looking like the mug."""
        if self.episode.known_match is not None:
            self.episode.rejected.add(self.episode.known_match)

    def choose_for_recognition(self, event: EventData) -> None:
        self.episode.purpose = CollectPurpose.RECOGNISE

    def choose_for_learning(self, event: EventData) -> None:
        self.episode.purpose = CollectPurpose.LEARN

    def reprompt(self, event: EventData) -> None:
        """After help, a greeting, thanks or the list of known objects, ask the pending question again."""
        if self.state in QUESTION_PROMPTS:
            self.speak(QUESTION_PROMPTS[self.state], {})

    def tell_known(self, event: EventData) -> None:
        """ "I know the mug (also called cup), the banana and the cup." """
        known = sorted(self._known(), key=lambda k: k.label)
        if not known:
            self._say("known_nothing")
            return
        items = [self._known_item(k) for k in known]
        self._say("known_labels", labels=spoken_list(items))

    def _known_item(self, known: KnownLabel) -> str:
        aliases = sorted({a for a in (clean_label(a) for a in known.aliases) if a and a != known.label})
        if aliases:
            return self.templates.render("known_item_aliases", label=known.label, labels=spoken_list(aliases))
        return self.templates.render("known_item", label=known.label)

    def misunderstood(self, event: EventData) -> None:
        self._misunderstandings += 1
        if self._misunderstandings > self.config.max_misunderstandings:
            self._misunderstandings = 0
            self._say("offer_help")
        else:
            self._say("rephrase")

    def answer_unexpected(self, event: EventData) -> None:
        self._say(UNEXPECTED.get(self.state, "answer_please"), label=self.episode.label or "object")

    def start_recognition(self, event: EventData) -> None:
        focus = self._look().focus
        self._collect(
            CollectPurpose.RECOGNISE,
            self.config.recognise_views,
            self.config.views_timeout_s,
            focus.object_id if focus else None,
        )

    def merge_alias(self, event: EventData) -> None:
        episode = self.episode
        assert episode.label is not None and episode.known_match is not None
        self.ports.memory.alias(episode.label, episode.known_match)
        self._say("alias_merged", label=episode.label, known=episode.known_match)
        episode.label = episode.known_match
        self.start_learning(event)

    def start_learning(self, event: EventData) -> None:
        self.episode.reject_recognised()
        self._say("show_me", label=self.episode.label)
        self.episode.kept_views, self.episode.kept_count = [], 0
        self.episode.deadline = self.clock() + self.config.views_timeout_s
        scene = self._look()
        if scene.objects and scene.focus is None:  # several objects: which one, before any view
            self.trigger(VIEWS_AMBIGUOUS)  # queued: handled right after this event
            return
        self._collect(CollectPurpose.LEARN, self.config.learn_views, self.config.views_timeout_s)

    def look_again(self, event: EventData) -> None:
        """Collect again until the deadline: perception gives up on an empty table sooner than the user."""
        assert self.episode.deadline is not None
        remaining = max(1, self.config.learn_views - self.episode.kept_count)
        self._collect(CollectPurpose.LEARN, remaining, self.episode.deadline - self.clock())

    def wait_for_lost_object(self, event: EventData) -> None:
        remaining = max(1, self.config.learn_views - self.episode.kept_count)
        self.episode.deadline = self.clock() + self.config.reappear_timeout_s
        self._collect(CollectPurpose.LEARN, remaining, self.config.reappear_timeout_s)

    def publish_progress(self, event: EventData) -> None:
        collected, total = event.kwargs["collected"], event.kwargs["total"]
        self._publish(self._change(self.state, VIEWS_PROGRESS, collected=collected, total=total))

    def keep_last_views(self, event: EventData) -> None:
        """The collection that completed learning joins the partial ones kept before it."""
        result = self.episode.result
        if result is not None and result.views is not None:
            self.episode.kept_views.append(result.views)
            self.episode.kept_count += max(0, result.count)

    def learn_kept(self, event: EventData) -> None:
        episode = self.episode
        assert episode.label is not None
        label = canonical(episode.label, self._known()) or episode.label
        self.ports.memory.learn(label, list(episode.kept_views))

    def forget_label(self, event: EventData) -> None:
        assert self.episode.label is not None
        forgotten = self.ports.memory.forget(self.episode.label)
        self._say("forgot" if forgotten else "forget_unknown", label=self.episode.label)

    def forget_everything(self, event: EventData) -> None:
        for known in self.ports.memory.labels():
            self.ports.memory.forget(known.label)

    def clear_timers(self, event: EventData) -> None:
        self.timers.clear()
