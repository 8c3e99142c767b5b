"""The dialogue manager: the robot's central hub (Part et al., Sec. III-A), as one ``transitions`` table.

Why a state machine: the paper used OpenDial with hand-written rules; a declared table of states and
transitions is the same idea, but every path the conversation can take is visible in one place and can be
drawn (``apprentice dialogue graph``). Callbacks are named in the table and are methods of the manager.

The manager is synchronous and event-driven. Its owner feeds it events (``on_user_utterance``,
``on_views_progress``, ``on_views_collected``, ``on_scene``, ``tick``/``on_timeout``, ``on_component_down``/
``on_component_up``); each event is handled to completion under a lock, and an event raised while another is
being handled (a port answering synchronously from inside a call) is queued and handled right after. It
never raises to its caller: a failing port is answered with a polite sentence and the conversation returns to
``idle``, with the memory untouched.
"""

from __future__ import annotations

import logging
import re
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from transitions import EventData, Machine

from dialogue.clock import Clock, Timers
from dialogue.config import DialogueConfig
from dialogue.ports import (
    CollectPurpose,
    CollectRequest,
    CollectResult,
    CollectStatus,
    Intent,
    KnownLabel,
    PortError,
    Ports,
    Recognition,
    Scene,
    StateChange,
    Understood,
    ViewsProgress,
)
from dialogue.similarity import most_similar
from dialogue.templates import Templates, spoken_list

log = logging.getLogger(__name__)

IDLE = "idle"
RECOGNISING = "recognising"
AWAITING_FEEDBACK = "awaiting_feedback"
CONFIRMING_LABEL = "confirming_label"
ASKING_NAME = "asking_name"
CONFIRMING_ALIAS = "confirming_alias"
LEARNING = "learning"
OBJECT_LOST = "object_lost"
CONFIRMING_FORGET = "confirming_forget"
CHOOSING_OBJECT = "choosing_object"

STATES = [
    IDLE,
    RECOGNISING,
    AWAITING_FEEDBACK,
    CONFIRMING_LABEL,
    ASKING_NAME,
    CONFIRMING_ALIAS,
    LEARNING,
    OBJECT_LOST,
    CONFIRMING_FORGET,
    CHOOSING_OBJECT,
]
COLLECTING = frozenset({RECOGNISING, LEARNING, OBJECT_LOST})
QUESTIONS = frozenset({AWAITING_FEEDBACK, CONFIRMING_LABEL, ASKING_NAME, CONFIRMING_ALIAS})
ANSWERING = QUESTIONS | {CONFIRMING_FORGET, CHOOSING_OBJECT}  # states with an answer time-out
NOT_IDLE = [s for s in STATES if s != IDLE]

# Triggers that are not intents: derived from the user's words, or events from perception and timers.
NAME = "name"  # a name given where one was asked for (entity, or a bare noun phrase)
VIEWS_PROGRESS = "views_progress"
VIEWS_COMPLETE = "views_complete"
VIEWS_LOST = "views_lost"
VIEWS_NONE = "views_none"
VIEWS_AMBIGUOUS = "views_ambiguous"
VIEWS_FAILED = "views_failed"
VIEWS_TIMEOUT = "views_timeout"
ANSWER_TIMEOUT = "answer_timeout"
OBJECT_CHOSEN = "object_chosen"
TIMERS = {"answer": ANSWER_TIMEOUT, "views": VIEWS_TIMEOUT}
STATUS_TRIGGER = {
    CollectStatus.COMPLETE: VIEWS_COMPLETE,
    CollectStatus.LOST: VIEWS_LOST,
    CollectStatus.TIMEOUT: VIEWS_TIMEOUT,
    CollectStatus.NO_OBJECT: VIEWS_NONE,
    CollectStatus.AMBIGUOUS: VIEWS_AMBIGUOUS,
    CollectStatus.FAILED: VIEWS_FAILED,
}
# Components an intent needs; asked for while one is down, the robot says so instead of trying.
NEEDS = {
    Intent.RECOGNIZE: ("camera", "vision", "memory"),
    Intent.REQUEST_LEARN: ("memory",),
    Intent.FORGET: ("memory",),
    Intent.LIST_KNOWN: ("memory",),
}
MIN_LOOK_AGAIN_S = 1.0  # less time left than this: no new collection while waiting for the object
WATCHDOG_GRACE_S = 2.0  # perception reports its own time-out first; this only catches a silent one
MAX_LABEL_CHARS = 60
_DETERMINERS = re.compile(r"^(?:(?:a|an|the|this|that|my|your|some)\s+)+")
_BARE_NAME = re.compile(r"^[^\W\d_]+(?:[ '\-][^\W\d_]+){0,3}$")
# Intents that, where a name was asked for, are an attempt at answering it (with or without a name);
# the others (help, greet, list, cancel, goodbye, out of scope) are handled as themselves anywhere.
NAME_ANSWERS = frozenset(
    {Intent.REQUEST_LEARN, Intent.REJECT, Intent.CONFIRM, Intent.RECOGNIZE, Intent.FORGET}
)
# Intents a bare noun phrase ("Soda can.") is taken as a name for, however sure the NLU is.
NAMING_INTENTS = frozenset({Intent.REQUEST_LEARN, Intent.OUT_OF_SCOPE})


def _t(trigger: str, source: str | list[str], dest: str | None, **callbacks: Any) -> dict[str, Any]:
    # Plain str: an Intent member hashes by its name, and transitions looks triggers up in a dict.
    return {"trigger": str(trigger), "source": source, "dest": dest, **callbacks}


def _label_given(trigger: str, source: str | list[str]) -> list[dict[str, Any]]:
    """What happens once the user has named the object: confirm it, ask about a similar label, or learn."""
    return [
        _t(
            trigger,
            source,
            IDLE,
            prepare="take_label",
            unless="has_label",
            conditions="names_exhausted",
            after="give_up_names",
        ),
        _t(trigger, source, ASKING_NAME, unless="has_label", after="ask_name"),
        _t(trigger, source, IDLE, conditions="names_exhausted", after="give_up_names"),
        _t(trigger, source, CONFIRMING_LABEL, conditions="must_confirm", after="ask_did_you_say"),
        _t(trigger, source, CONFIRMING_ALIAS, conditions="has_similar_known", after="ask_same_as"),
        _t(trigger, source, LEARNING, after="start_learning"),
    ]


def _recognise_request(trigger: str, source: str | list[str]) -> list[dict[str, Any]]:
    """'What is this?': look at the table first, so an empty or crowded table is answered at once."""
    return [
        _t(trigger, source, IDLE, prepare="look", conditions="no_object", after="say_no_object"),
        _t(trigger, source, CHOOSING_OBJECT, conditions="ambiguous", after="ask_which_for_recognition"),
        _t(trigger, source, ASKING_NAME, conditions="knows_nothing", after="say_unknown_object"),
        _t(trigger, source, RECOGNISING, after="start_recognition"),
    ]


def _object_chosen(trigger: str) -> list[dict[str, Any]]:
    return [
        _t(trigger, CHOOSING_OBJECT, IDLE, prepare="look", conditions="no_object", after="say_no_object"),
        _t(trigger, CHOOSING_OBJECT, None, conditions="ambiguous", after="say_still_several"),
        _t(trigger, CHOOSING_OBJECT, LEARNING, conditions="choosing_for_learning", after="start_learning"),
        _t(trigger, CHOOSING_OBJECT, RECOGNISING, after="start_recognition"),
    ]


def _learning_ends(trigger: str, source: str | list[str] = [LEARNING, OBJECT_LOST]) -> list[dict[str, Any]]:  # noqa: B006
    """Views stopped coming during learning: learn from what was kept if it is enough, else give up."""
    return [
        _t(trigger, source, IDLE, conditions="enough_views", after="learn_partially"),
        _t(trigger, source, IDLE, after="abandon_learning"),
    ]


TRANSITIONS: list[dict[str, Any]] = [
    # --- anywhere: social, help, knowledge, misunderstanding, cancel ------------------------------------
    _t(Intent.HELP, "*", None, after="say_help"),
    _t(Intent.GREET, "*", None, after="say_greet"),
    _t(Intent.LIST_KNOWN, "*", None, after="say_known"),
    _t(Intent.OUT_OF_SCOPE, "*", None, after="say_misunderstood"),
    _t(Intent.GOODBYE, "*", IDLE, after="say_goodbye"),
    _t(Intent.CANCEL, IDLE, None, after="say_nothing_to_cancel"),
    _t(Intent.CANCEL, NOT_IDLE, IDLE, after="say_cancelled"),
    # --- recognition ------------------------------------------------------------------------------------
    *_recognise_request(Intent.RECOGNIZE, [IDLE, AWAITING_FEEDBACK]),
    _t(VIEWS_COMPLETE, RECOGNISING, ASKING_NAME, prepare="recognise", conditions="unknown",
       after="say_unknown_object"),
    _t(VIEWS_COMPLETE, RECOGNISING, AWAITING_FEEDBACK, conditions="confident", after="say_recognised"),
    _t(VIEWS_COMPLETE, RECOGNISING, AWAITING_FEEDBACK, after="say_recognised_unsure"),
    _t(VIEWS_LOST, RECOGNISING, IDLE, after="say_object_gone"),
    _t(VIEWS_NONE, RECOGNISING, IDLE, after="say_no_object"),
    _t(VIEWS_TIMEOUT, RECOGNISING, IDLE, after="say_views_timeout"),
    _t(VIEWS_AMBIGUOUS, RECOGNISING, CHOOSING_OBJECT, after="ask_which_for_recognition"),
    _t(VIEWS_FAILED, sorted(COLLECTING), IDLE, after="say_vision_failed"),
    # --- feedback on a recognition ----------------------------------------------------------------------
    _t(Intent.CONFIRM, AWAITING_FEEDBACK, IDLE, after="say_thanks"),
    _t(Intent.REJECT, AWAITING_FEEDBACK, ASKING_NAME, unless="has_entity", after="ask_what_then"),
    *_label_given(Intent.REJECT, AWAITING_FEEDBACK),
    *_label_given(Intent.REQUEST_LEARN, [IDLE, AWAITING_FEEDBACK]),
    # --- naming -----------------------------------------------------------------------------------------
    *_label_given(NAME, ASKING_NAME),
    _t(Intent.CONFIRM, CONFIRMING_LABEL, CONFIRMING_ALIAS, conditions="has_similar_known",
       after="ask_same_as"),
    _t(Intent.CONFIRM, CONFIRMING_LABEL, LEARNING, after="start_learning"),
    _t(Intent.REJECT, CONFIRMING_LABEL, IDLE, prepare="count_rejection", unless="has_entity",
       conditions="names_exhausted", after="give_up_names"),
    _t(Intent.REJECT, CONFIRMING_LABEL, ASKING_NAME, unless="has_entity", after="ask_name_again"),
    *_label_given(Intent.REJECT, CONFIRMING_LABEL),
    *_label_given(Intent.REQUEST_LEARN, CONFIRMING_LABEL),
    _t(Intent.CONFIRM, CONFIRMING_ALIAS, LEARNING, after="merge_alias"),
    _t(Intent.REJECT, CONFIRMING_ALIAS, LEARNING, after="keep_apart"),
    # --- several objects --------------------------------------------------------------------------------
    *_object_chosen(Intent.CONFIRM),
    *_object_chosen(Intent.RECOGNIZE),
    *_object_chosen(OBJECT_CHOSEN),
    _t(Intent.REJECT, CHOOSING_OBJECT, IDLE, after="say_cancelled"),
    _t(ANSWER_TIMEOUT, CHOOSING_OBJECT, IDLE, after="say_choose_timeout"),
    # --- learning ---------------------------------------------------------------------------------------
    _t(VIEWS_PROGRESS, LEARNING, None, after="publish_progress"),
    _t(VIEWS_PROGRESS, OBJECT_LOST, LEARNING, after="say_object_back"),
    _t(VIEWS_COMPLETE, [LEARNING, OBJECT_LOST], IDLE, after="finish_learning"),
    _t(VIEWS_LOST, LEARNING, OBJECT_LOST, after="ask_to_show_again"),
    *_learning_ends(VIEWS_LOST, OBJECT_LOST),  # lost again: perception already waited for it
    _t(VIEWS_AMBIGUOUS, LEARNING, CHOOSING_OBJECT, unless="has_views", after="ask_which_for_learning"),
    *_learning_ends(VIEWS_AMBIGUOUS),
    _t(VIEWS_NONE, [LEARNING, OBJECT_LOST], None, conditions="still_waiting", after="look_again"),
    *_learning_ends(VIEWS_NONE),
    *_learning_ends(VIEWS_TIMEOUT),
    # --- forgetting -------------------------------------------------------------------------------------
    _t(Intent.FORGET, IDLE, None, prepare="take_forget_label", unless="has_label", after="ask_forget_which"),
    _t(Intent.FORGET, IDLE, None, conditions="label_unknown", after="say_forget_unknown"),
    _t(Intent.FORGET, IDLE, CONFIRMING_FORGET, after="ask_forget"),
    _t(Intent.CONFIRM, CONFIRMING_FORGET, IDLE, after="do_forget"),
    _t(Intent.REJECT, CONFIRMING_FORGET, IDLE, after="say_kept"),
    _t(ANSWER_TIMEOUT, CONFIRMING_FORGET, IDLE, after="say_forget_timeout"),
    # --- unanswered questions ---------------------------------------------------------------------------
    _t(ANSWER_TIMEOUT, sorted(QUESTIONS), IDLE, after="say_answer_timeout"),
]  # fmt: skip


class DialogueManager:
    """Decides what the robot does and says; see the module docstring for the event contract."""

    # The current episode (one object being recognised, named or learned), reset on return to idle.
    label: str | None
    recognised: str | None
    known_match: str | None
    _rejected: set[str]
    _name_attempts: int
    _purpose: CollectPurpose
    _recognition: Recognition | None
    _result: CollectResult | None
    _scene: Scene | None
    _kept_views: list[object]
    _kept_count: int
    _deadline: float | None  # until when the user may still show the object being learned
    _progress: tuple[int, int]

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
        self.state = IDLE
        self.down: set[str] = set()
        self.spoken: list[str] = []
        self._lock = threading.RLock()
        self._queue: deque[Callable[[], object]] = deque()
        self._draining = False
        self._request_seq = 0
        self._request_progressed = False  # the collection in flight has reported a view
        self._request: CollectRequest | None = None
        self._misunderstandings = 0
        self._reset_episode()
        self._machine = Machine(
            model=self,
            states=STATES,
            transitions=TRANSITIONS,
            initial=IDLE,
            send_event=True,
            auto_transitions=False,
            after_state_change="_after_state_change",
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
        return self._submit(lambda: self._handle_utterance(text, source, confidence, understood))

    def on_views_progress(self, progress: ViewsProgress) -> None:
        self._submit(lambda: self._handle_progress(progress))

    def on_views_collected(self, result: CollectResult) -> None:
        self._submit(lambda: self._handle_collected(result))

    def on_scene(self, scene: Scene) -> None:
        """Perception saw the scene change; lets a choice between several objects resolve by itself."""
        if scene.focus is not None:
            self._submit(lambda: self._fire_event(OBJECT_CHOSEN))

    def on_timeout(self, name: str) -> None:
        """Fire the armed timer ``name`` ("answer" or "views") now; a timer not armed is ignored."""
        self._submit(lambda: self._handle_timeout(name))

    def tick(self) -> None:
        """Fire every timer whose deadline has passed on the manager's clock."""
        self._submit(self._fire_due_timers)

    def on_component_down(self, name: str) -> None:
        self._submit(lambda: self._handle_component(name, up=False))

    def on_component_up(self, name: str) -> None:
        self._submit(lambda: self._handle_component(name, up=True))

    @property
    def busy(self) -> bool:
        """True while a view collection is in flight (its completion will come back as an event) or an
        event is being handled (e.g. the views just came and the memory is recognising them)."""
        return self._request is not None or self._draining

    @property
    def awaiting_object(self) -> bool:
        """True while learning waits for the user to show the object: a collection without a view yet."""
        request = self._request
        return (
            request is not None and request.purpose == CollectPurpose.LEARN and not self._request_progressed
        )

    def next_deadline(self) -> float | None:
        return self.timers.next_deadline()

    def snapshot(self) -> StateChange:
        return self._change(self.state, "snapshot")

    # --- event loop -------------------------------------------------------------------------------------

    def _submit(self, handler: Callable[[], object]) -> list[str]:
        with self._lock:
            start = len(self.spoken)
            self._queue.append(handler)
            if self._draining:
                return []
            self._draining = True
            try:
                while self._queue:
                    self._guarded(self._queue.popleft())
            finally:
                self._draining = False
            said = self.spoken[start:]
            del self.spoken[: max(0, len(self.spoken) - 1000)]  # a bounded transcript
            return said

    def _guarded(self, handler: Callable[[], object]) -> None:
        try:
            handler()
        except PortError as exc:
            log.warning("port failed: %s", exc)
            self._say("component_unavailable", component=exc.component)
            self._abort()
        except Exception:
            log.exception("dialogue manager error in state %s", self.state)
            self._say("internal_error")
            self._abort()

    def _abort(self) -> None:
        """Back to idle whatever happened; the memory is only ever changed by completed operations."""
        self._cancel_collect()
        if self.state != IDLE:
            previous, self.state = self.state, IDLE
            self._publish(self._change(previous, "abort"))
        self.timers.clear()
        self._reset_episode()

    def _fire_event(self, trigger: str, **kwargs: Any) -> bool:
        """Fire ``trigger`` if the current state has a transition for it; non-user events may be stale."""
        if trigger not in self._machine.get_triggers(self.state):
            log.debug("ignoring %s in state %s", trigger, self.state)
            return False
        self._scene = None
        self._machine.events[trigger].trigger(self, **kwargs)
        if self.state == IDLE:
            self._reset_episode()  # answered in place (e.g. "forget the kettle"): nothing stays pending
        return True

    # --- user utterances --------------------------------------------------------------------------------

    def _handle_utterance(
        self, text: str, source: str, confidence: float | None, understood: Understood | None
    ) -> None:
        text = " ".join(str(text).split())
        unsure = source == "asr" and confidence is not None and confidence < self.config.asr_min_confidence
        if not text or unsure:
            self._say("repeat")
        elif understood is None and "nlu" in self.down:
            self._say("component_unavailable", component="nlu")
        else:
            self._handle_understood(understood or self.ports.understanding.parse(text), text)
        if self.state in ANSWERING:
            self.timers.arm("answer", self.config.answer_timeout_s)

    def _handle_understood(self, understood: Understood, text: str) -> None:
        intent = Intent.parse(str(understood.intent))
        label = clean_label(understood.entity)
        trigger = str(intent)
        if self.state == ASKING_NAME:
            label = label or self._bare_name(intent, understood.confidence, text)
            if label is not None or intent in NAME_ANSWERS:
                trigger = NAME  # an answer to "what is it?", counted when it holds no name
        elif intent == Intent.CONFIRM and label is not None and label != self._proposed():
            # "It's mug." is a statement of the name, not a yes to what the robot proposed.
            trigger = str(Intent.REQUEST_LEARN if self.state == IDLE else Intent.REJECT)
        if intent != Intent.OUT_OF_SCOPE:
            self._misunderstandings = 0
        missing = [c for c in NEEDS.get(intent, ()) if c in self.down]
        if missing:
            self._say("component_unavailable", component=missing[0])
        elif not self._fire_event(trigger, label=label):
            self._say_unexpected()

    def _bare_name(self, intent: Intent, confidence: float, text: str) -> str | None:
        """A bare noun phrase ("Soda can.") answering "what is it?", unless the NLU is sure it is more."""
        if not _BARE_NAME.match(text.rstrip(".!?")):
            return None
        if intent in NAMING_INTENTS or confidence < self.config.bare_name_confidence:
            return clean_label(text)
        return None

    def _proposed(self) -> str | None:
        """The label the robot's pending question put forward ("It's a shampoo.", "Did you say soda?")."""
        return {AWAITING_FEEDBACK: self.recognised, CONFIRMING_LABEL: self.label}.get(self.state)

    def _say_unexpected(self) -> None:
        key = {
            IDLE: "nothing_pending",
            RECOGNISING: "still_looking",
            LEARNING: "still_learning",
            OBJECT_LOST: "still_learning",
            ASKING_NAME: "ask_name",
            CHOOSING_OBJECT: "still_several",
            AWAITING_FEEDBACK: "not_now",
        }.get(self.state, "answer_please")
        self._say(key, label=self.label or "object")

    # --- perception and timer events --------------------------------------------------------------------

    def _handle_progress(self, progress: ViewsProgress) -> None:
        if self._request is not None and progress.request_id == self._request.request_id:
            self._request_progressed = True
            self._progress = (self._kept_count + max(0, progress.collected), self.config.learn_views)
            self._fire_event(VIEWS_PROGRESS)

    def _handle_collected(self, result: CollectResult) -> None:
        if self._request is None or result.request_id != self._request.request_id:
            log.debug("ignoring stale collection result %s", result.request_id)
            return
        request, self._request = self._request, None
        self.timers.disarm("views")
        self._result = result
        partial = result.status != CollectStatus.COMPLETE and result.views is not None
        if partial and request.purpose == CollectPurpose.LEARN:
            self._keep_views(result)
        self._fire_event(STATUS_TRIGGER.get(result.status, VIEWS_FAILED))

    def _handle_timeout(self, name: str) -> None:
        if self.timers.armed(name):
            self.timers.disarm(name)
            self._timer_fired(name)

    def _fire_due_timers(self) -> None:
        for name in self.timers.pop_due():
            self._timer_fired(name)

    def _timer_fired(self, name: str) -> None:
        if name == "views":
            self._cancel_collect()
        self._fire_event(TIMERS.get(name, ""))

    def _handle_component(self, name: str, up: bool) -> None:
        if up:
            if name in self.down:
                self.down.discard(name)
                self._say("component_back", component=name)
            return
        if name in self.down:
            return
        self.down.add(name)
        self._say("component_down", component=name)
        if self.state != IDLE and name in ("camera", "vision", "memory"):
            self._abort()

    # --- conditions (named in the table) ----------------------------------------------------------------

    def has_label(self, event: EventData) -> bool:
        return self.label is not None

    def has_entity(self, event: EventData) -> bool:
        return event.kwargs.get("label") is not None

    def names_exhausted(self, event: EventData) -> bool:
        return self._name_attempts >= self.config.max_name_attempts

    def must_confirm(self, event: EventData) -> bool:
        return self.config.confirm_labels

    def has_similar_known(self, event: EventData) -> bool:
        assert self.label is not None
        self.known_match = None
        known = self._known()
        if self.ports.similarity is None or self._canonical(self.label, known) is not None:
            return False
        candidates = {name: k.label for k in known for name in (k.label, *k.aliases)}
        for rejected in self._rejected:
            candidates.pop(rejected, None)
        match = most_similar(self.ports.similarity, self.label, candidates, self.config.alias_similarity)
        if match is not None:
            self.known_match = candidates[match[0]]
        return self.known_match is not None

    def no_object(self, event: EventData) -> bool:
        return not self._look().objects

    def ambiguous(self, event: EventData) -> bool:
        return self._look().focus is None

    def knows_nothing(self, event: EventData) -> bool:
        return not self._known()

    def unknown(self, event: EventData) -> bool:
        return self._recognition is None or self._recognition.label is None

    def confident(self, event: EventData) -> bool:
        assert self._recognition is not None
        return self._recognition.confidence >= self.config.confident_recognition

    def choosing_for_learning(self, event: EventData) -> bool:
        return self._purpose == CollectPurpose.LEARN

    def has_views(self, event: EventData) -> bool:
        return self._kept_count > 0

    def still_waiting(self, event: EventData) -> bool:
        """Perception saw no object yet, but the user still has time to show it."""
        return self._deadline is not None and self._deadline - self.clock() >= MIN_LOOK_AGAIN_S

    def enough_views(self, event: EventData) -> bool:
        return self._kept_count >= max(1, self.config.min_learn_views)

    def label_unknown(self, event: EventData) -> bool:
        assert self.label is not None
        canonical = self._canonical(self.label, self._known())
        if canonical is not None:
            self.label = canonical
        return canonical is None

    # --- preparations (named in the table; run before the conditions) -----------------------------------

    def take_label(self, event: EventData) -> None:
        """The name the user gave; an answer without one counts as a failed attempt at naming."""
        self.label = event.kwargs.get("label")
        if self.label is None:
            self._name_attempts += 1

    def count_rejection(self, event: EventData) -> None:
        self._name_attempts += 1

    def take_forget_label(self, event: EventData) -> None:
        self.label = event.kwargs.get("label")

    def look(self, event: EventData) -> None:
        self._look()

    def recognise(self, event: EventData) -> None:
        views = self._result.views if self._result is not None else None
        self._recognition = self.ports.memory.recognise(views)
        if self._recognition.label is not None:
            label = clean_label(self._recognition.label)
            self._recognition = Recognition(label, self._recognition.confidence)

    # --- actions (named in the table; run after the state changed) --------------------------------------

    def say_help(self, event: EventData) -> None:
        self._say("help")
        self._reprompt()

    def say_greet(self, event: EventData) -> None:
        self._say("greet")
        self._reprompt()

    def say_known(self, event: EventData) -> None:
        labels = sorted(k.label for k in self._known())
        self._say("known_labels", labels=spoken_list(labels)) if labels else self._say("known_nothing")
        self._reprompt()

    def say_misunderstood(self, event: EventData) -> None:
        self._misunderstandings += 1
        if self._misunderstandings > self.config.max_misunderstandings:
            self._misunderstandings = 0
            self._say("offer_help")
        else:
            self._say("rephrase")

    def say_goodbye(self, event: EventData) -> None:
        self._say("goodbye")

    def say_nothing_to_cancel(self, event: EventData) -> None:
        self._say("nothing_to_cancel")

    def say_cancelled(self, event: EventData) -> None:
        self._say("cancelled")

    def say_no_object(self, event: EventData) -> None:
        self._say("no_object")

    def say_object_gone(self, event: EventData) -> None:
        self._say("object_gone")

    def say_views_timeout(self, event: EventData) -> None:
        self._say("views_timeout")

    def say_vision_failed(self, event: EventData) -> None:
        self._say("component_unavailable", component="vision")

    def ask_which_for_recognition(self, event: EventData) -> None:
        self._purpose = CollectPurpose.RECOGNISE
        self._say("several_objects")

    def ask_which_for_learning(self, event: EventData) -> None:
        self._purpose = CollectPurpose.LEARN
        self._say("several_objects")

    def say_still_several(self, event: EventData) -> None:
        self._say("still_several")

    def say_choose_timeout(self, event: EventData) -> None:
        self._say("choose_timeout")

    def start_recognition(self, event: EventData) -> None:
        self._say("looking")
        focus = self._scene.focus if self._scene is not None else None
        self._collect(
            CollectPurpose.RECOGNISE,
            self.config.recognise_views,
            self.config.views_timeout_s,
            focus.object_id if focus else None,
        )

    def say_unknown_object(self, event: EventData) -> None:
        self._say("unknown_object")

    def say_recognised(self, event: EventData) -> None:
        assert self._recognition is not None and self._recognition.label is not None
        self.recognised = self._recognition.label
        self._say("recognised", label=self.recognised)

    def say_recognised_unsure(self, event: EventData) -> None:
        assert self._recognition is not None and self._recognition.label is not None
        self.recognised = self._recognition.label
        self._say("recognised_unsure", label=self.recognised)

    def say_thanks(self, event: EventData) -> None:
        self._say("feedback_thanks")

    def ask_what_then(self, event: EventData) -> None:
        self._reject_recognised()
        self._say("what_is_it_then")

    def ask_name(self, event: EventData) -> None:
        self._say("ask_name")

    def ask_name_again(self, event: EventData) -> None:
        self._say("ask_name_again")

    def give_up_names(self, event: EventData) -> None:
        self._say("name_attempts_exhausted")

    def ask_did_you_say(self, event: EventData) -> None:
        self._reject_recognised()
        self._say("did_you_say", label=self.label)

    def ask_same_as(self, event: EventData) -> None:
        self._reject_recognised()
        self._say("same_as_known", label=self.label, known=self.known_match)

    def merge_alias(self, event: EventData) -> None:
        assert self.label is not None and self.known_match is not None
        self.ports.memory.alias(self.label, self.known_match)
        self._say("alias_merged", label=self.label, known=self.known_match)
        self.label = self.known_match
        self.start_learning(event)

    def keep_apart(self, event: EventData) -> None:
        self._say("alias_declined", label=self.label)
        self.start_learning(event)

    def start_learning(self, event: EventData) -> None:
        self._reject_recognised()
        self._say("show_me", label=self.label)
        self._kept_views, self._kept_count = [], 0
        self._deadline = self.clock() + self.config.views_timeout_s
        scene = self._look()
        if scene.objects and scene.focus is None:  # several objects: which one, before any view
            self._submit(lambda: self._fire_event(VIEWS_AMBIGUOUS))  # handled right after this event
            return
        self._collect(CollectPurpose.LEARN, self.config.learn_views, self.config.views_timeout_s)

    def look_again(self, event: EventData) -> None:
        """Collect again until the deadline: perception gives up on an empty table sooner than the user."""
        assert self._deadline is not None
        remaining = max(1, self.config.learn_views - self._kept_count)
        self._collect(CollectPurpose.LEARN, remaining, self._deadline - self.clock())

    def publish_progress(self, event: EventData) -> None:
        collected, total = self._progress
        self._publish(self._change(self.state, VIEWS_PROGRESS, collected=collected, total=total))

    def say_object_back(self, event: EventData) -> None:
        self._say("object_back", label=self.label)

    def ask_to_show_again(self, event: EventData) -> None:
        self._say("object_lost", label=self.label)
        remaining = max(1, self.config.learn_views - self._kept_count)
        self._deadline = self.clock() + self.config.reappear_timeout_s
        self._collect(CollectPurpose.LEARN, remaining, self.config.reappear_timeout_s)

    def finish_learning(self, event: EventData) -> None:
        assert self._result is not None
        if self._result.views is not None:
            self._kept_views.append(self._result.views)
        self._learn()
        self._say("finished_learning", label=self.label)

    def learn_partially(self, event: EventData) -> None:
        self._learn()
        self._say("learned_partially", label=self.label, count=self._kept_count)

    def abandon_learning(self, event: EventData) -> None:
        self._say("learning_abandoned", label=self.label)

    def ask_forget_which(self, event: EventData) -> None:
        self._say("forget_which")

    def say_forget_unknown(self, event: EventData) -> None:
        self._say("forget_unknown", label=self.label)

    def ask_forget(self, event: EventData) -> None:
        self._say("confirm_forget", label=self.label)

    def do_forget(self, event: EventData) -> None:
        assert self.label is not None
        if self.ports.memory.forget(self.label):
            self._say("forgot", label=self.label)
        else:
            self._say("forget_unknown", label=self.label)

    def say_kept(self, event: EventData) -> None:
        self._say("kept", label=self.label)

    def say_forget_timeout(self, event: EventData) -> None:
        self._say("forget_timeout", label=self.label)

    def say_answer_timeout(self, event: EventData) -> None:
        self._say("answer_timeout")

    # --- helpers ----------------------------------------------------------------------------------------

    def _after_state_change(self, event: EventData) -> None:
        if event.transition is None or event.transition.dest is None:
            return
        previous = event.transition.source
        if self.state not in ANSWERING:
            self.timers.disarm("answer")
        elif previous != self.state:
            self.timers.arm("answer", self.config.answer_timeout_s)
        if self.state not in COLLECTING:
            self._cancel_collect()
        self._publish(self._change(previous, event.event.name))
        if self.state == IDLE:
            self._reset_episode()

    def _reset_episode(self) -> None:
        self.label = None
        self.recognised = None
        self.known_match = None
        self._rejected = set()
        self._name_attempts = 0
        self._purpose = CollectPurpose.RECOGNISE
        self._recognition = None
        self._result = None
        self._scene = None
        self._kept_views = []
        self._kept_count = 0
        self._deadline = None
        self._progress = (0, self.config.learn_views)

    def _reject_recognised(self) -> None:
        """A label the robot proposed and the user corrected is never offered back as "the same"."""
        if self.recognised is not None and self.recognised != self.label:
            self._rejected.add(self.recognised)

    def _reprompt(self) -> None:
        """After help, a greeting or the list of known objects, ask the pending question again."""
        prompts = {
            CONFIRMING_LABEL: ("did_you_say", {"label": self.label}),
            CONFIRMING_FORGET: ("confirm_forget", {"label": self.label}),
            CONFIRMING_ALIAS: ("same_as_known", {"label": self.label, "known": self.known_match}),
            ASKING_NAME: ("ask_name", {}),
            CHOOSING_OBJECT: ("several_objects", {}),
        }
        if self.state in prompts:
            key, slots = prompts[self.state]
            self._say(key, **slots)

    def _look(self) -> Scene:
        if self._scene is None:
            self._scene = self.ports.perception.scene()
        return self._scene

    def _known(self) -> list[KnownLabel]:
        return [k for k in self.ports.memory.labels() if clean_label(k.label)]

    @staticmethod
    def _canonical(label: str, known: list[KnownLabel]) -> str | None:
        for k in known:
            if label == clean_label(k.label) or label in {clean_label(a) for a in k.aliases}:
                return k.label
        return None

    def _collect(
        self, purpose: CollectPurpose, n_views: int, timeout_s: float, object_id: str | None = None
    ) -> None:
        self._cancel_collect()
        self._purpose = purpose
        self._request_seq += 1
        self._request = CollectRequest(self._request_seq, purpose, n_views, timeout_s, object_id)
        self._request_progressed = False
        self.timers.arm("views", timeout_s + WATCHDOG_GRACE_S)
        self.ports.perception.start_collect(self._request)

    def _cancel_collect(self) -> None:
        self.timers.disarm("views")
        if self._request is not None:
            request, self._request = self._request, None
            try:
                self.ports.perception.cancel_collect(request.request_id)
            except PortError as exc:
                log.warning("could not cancel collection %d: %s", request.request_id, exc)

    def _keep_views(self, result: CollectResult) -> None:
        self._kept_views.append(result.views)
        self._kept_count += max(0, result.count)

    def _learn(self) -> None:
        assert self.label is not None
        if self._result is not None and self._result.status == CollectStatus.COMPLETE:
            self._kept_count += max(0, self._result.count)
        label = self._canonical(self.label, self._known()) or self.label
        self.ports.memory.learn(label, list(self._kept_views))

    def _say(self, key: str, **slots: Any) -> None:
        text = self.templates.render(key, **slots)
        if text:
            self.spoken.append(text)
            try:
                self.ports.speech.say(text)
            except Exception as exc:  # a mute robot still keeps its state and its transcript
                log.warning("could not say %r: %s", text, exc)

    def _change(self, previous: str, trigger: str, collected: int = 0, total: int = 0) -> StateChange:
        details = {}
        if self._recognition is not None:
            details = {
                "recognised": self._recognition.label or "unknown",
                "confidence": f"{self._recognition.confidence:.3f}",
            }
        return StateChange(
            state=self.state,
            previous=previous,
            trigger=trigger,
            label=self.label,
            collected=collected,
            total=total,
            stamp=self.clock(),
            details=details,
        )

    def _publish(self, change: StateChange) -> None:
        if self.ports.listener is not None:
            try:
                self.ports.listener.on_state(change)
            except Exception as exc:  # publishing is best effort; the conversation goes on
                log.warning("could not publish the state: %s", exc)


def clean_label(entity: str | None) -> str | None:
    """A label as spoken: lower case, single spaces, no determiner or end punctuation; None if unusable."""
    if entity is None:
        return None
    text = "".join(ch if ch.isprintable() else " " for ch in str(entity)).replace("_", " ").lower()
    text = _DETERMINERS.sub("", " ".join(text.split()).strip(" .,;:!?\"'"))
    if not text or len(text) > MAX_LABEL_CHARS or not any(ch.isalpha() for ch in text):
        return None
    return text
