"""The dialogue manager: the robot's central hub (Part et al., Sec. III-A), run by ``transitions`` from the
table in ``dialogue.table``.

The manager is synchronous and event-driven. Its owner feeds it events (``on_user_utterance``,
``on_views_progress``, ``on_views_collected``, ``on_scene``, ``tick``/``on_timeout``, ``on_component_down``/
``on_component_up``). Each is one trigger of a queued ``transitions`` machine: handled to completion under a
lock, and an event raised while another is being handled (a port answering synchronously from inside a call)
is queued by the machine and handled right after. It never raises to its caller: the machine's
``on_exception`` answers a failing port with a polite sentence and fires ``abort`` back to ``idle``, with the
memory untouched.

The callbacks the table names are methods here, in three kinds: *interpreters* turn an owner's event into
the table's trigger (NLU, recognition, which timer), *conditions* only read, and *actions* store what an event
brought (``before``) or start what comes next (``after``). What the robot says is mostly the rows' ``say=``.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any

from transitions import EventData, Machine
from transitions.extensions.states import Tags, add_state_features

from dialogue.clock import Clock, Timers
from dialogue.config import DialogueConfig
from dialogue.episode import Episode
from dialogue.labels import canonical, clean_label, is_bare_name, usable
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
from dialogue.states import (
    ABORT,
    ANSWERING,
    ASKING_NAME,
    AWAITING_FEEDBACK,
    COLLECTED,
    COLLECTING,
    COMPONENT_CHANGED,
    CONFIRMING_LABEL,
    DOUBTING_NAME,
    HEARD,
    IDLE,
    NAME,
    OBJECT_CHOSEN,
    PROGRESSED,
    QUESTIONS,
    STATES,
    STATUS_TRIGGER,
    TICKED,
    TIMER_DUE,
    TIMERS,
    VIEWS_AMBIGUOUS,
    VIEWS_FAILED,
    VIEWS_PROGRESS,
    state_specs,
)
from dialogue.table import (
    INPUTS,
    NAME_ANSWERS,
    NAMING_INTENTS,
    NEEDS,
    QUESTION_PROMPTS,
    TRANSITIONS,
    UNEXPECTED,
    Field,
    SayingTransition,
)
from dialogue.templates import Templates, spoken_list

__all__ = [
    "ANSWERING", "ASKING_NAME", "AWAITING_FEEDBACK", "COLLECTING", "IDLE", "QUESTIONS", "STATES",
    "TRANSITIONS", "DialogueManager", "clean_label",
]  # fmt: skip

log = logging.getLogger(__name__)

MIN_LOOK_AGAIN_S = 1.0  # less time left than this: no new collection while waiting for the object
WATCHDOG_GRACE_S = 2.0  # perception reports its own time-out first; this only catches a silent one
MAX_TRANSCRIPT = 1000


@add_state_features(Tags)
class _Machine(Machine):
    """A queued machine over tagged states whose rows may say something (``say=``)."""

    transition_cls = SayingTransition


class DialogueManager:
    """Decides what the robot does and says; see the module docstring for the event contract."""

    state: str  # set and changed by the machine only
    trigger: Callable[..., bool]  # transitions' model method: fire (or, while handling, queue) a trigger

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
        self.down: set[str] = set()
        self.spoken: list[str] = []
        self._lock = threading.RLock()
        self._handling = False  # an owner's event is being handled (queued follow-ups included)
        self._request_seq = 0
        self._request: CollectRequest | None = None
        self._request_progressed = False  # the collection in flight has reported a view
        self._scene: Scene | None = None  # what the camera shows, looked at once per event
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

    # --- interpreters: an owner's event becomes a trigger of the table ------------------------------------

    def interpret_utterance(self, event: EventData) -> None:
        text = " ".join(str(event.kwargs["text"]).split())
        source, confidence = event.kwargs["source"], event.kwargs["confidence"]
        understood: Understood | None = event.kwargs["understood"]
        self._answer_timeout_s = self.config.answer_timeout(source)
        if self.state in ANSWERING:
            self.timers.arm("answer", self._answer_timeout_s)  # the user spoke: the answer time restarts
        unsure = source == "asr" and confidence is not None and confidence < self.config.asr_min_confidence
        if not text or unsure:
            self._say("repeat")
        elif understood is None and "nlu" in self.down:
            self._say("component_unavailable", component="nlu")
        else:
            self._understood(understood or self.ports.understanding.parse(text), text)

    def _understood(self, understood: Understood, text: str) -> None:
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
        else:
            self.trigger(trigger, label=label)

    def _bare_name(self, intent: Intent, confidence: float, text: str) -> str | None:
        """A bare noun phrase ("Soda can.") answering "what is it?", unless the NLU is sure it is more."""
        if is_bare_name(text) and (intent in NAMING_INTENTS or confidence < self.config.bare_name_confidence):
            return clean_label(text)
        return None

    def _proposed(self) -> str | None:
        """The label the robot's pending question put forward ("It's a shampoo.", "Did you say soda?")."""
        proposals = {AWAITING_FEEDBACK: self.episode.recognised, CONFIRMING_LABEL: self.episode.label}
        return proposals.get(self.state, self.episode.label if self.state == DOUBTING_NAME else None)

    def interpret_progress(self, event: EventData) -> None:
        progress: ViewsProgress = event.kwargs["progress"]
        if self._request is not None and progress.request_id == self._request.request_id:
            self._request_progressed = True
            collected = self.episode.kept_count + max(0, progress.collected)
            self.trigger(VIEWS_PROGRESS, collected=collected, total=self.config.learn_views)

    def interpret_collected(self, event: EventData) -> None:
        result: CollectResult = event.kwargs["result"]
        if self._request is None or result.request_id != self._request.request_id:
            log.debug("ignoring stale collection result %s", result.request_id)
            return
        request, self._request = self._request, None
        self.timers.disarm("views")
        self.episode.result = result
        if result.status == CollectStatus.COMPLETE:
            self.episode.recognition = self._recognise(request.purpose, result.views)
        elif result.views is not None and request.purpose == CollectPurpose.LEARN:
            self.episode.kept_views.append(result.views)
            self.episode.kept_count += max(0, result.count)
        self.trigger(STATUS_TRIGGER.get(result.status, VIEWS_FAILED))

    def _recognise(self, purpose: CollectPurpose, views: object) -> Recognition | None:
        """What the object is: asked for ("What is this?"), or to check a name being taught (issue 12)."""
        if purpose == CollectPurpose.LEARN and not self._known():
            return None
        recognition = self.ports.memory.recognise(views)
        return Recognition(clean_label(recognition.label), recognition.confidence)

    def interpret_timer(self, event: EventData) -> None:
        name = event.kwargs["name"]
        if self.timers.armed(name):
            self.timers.disarm(name)
            self._timer_fired(name)

    def fire_due_timers(self, event: EventData) -> None:
        for name in self.timers.pop_due():
            self._timer_fired(name)

    def _timer_fired(self, name: str) -> None:
        if name == "views":
            self._cancel_collect()
        if name in TIMERS:
            self.trigger(TIMERS[name])

    def interpret_component(self, event: EventData) -> None:
        name, up = event.kwargs["name"], event.kwargs["up"]
        if up:
            if name in self.down:
                self.down.discard(name)
                self._say("component_back", component=name)
        elif name not in self.down:
            self.down.add(name)
            self._say("component_down", component=name)
            if self.state != IDLE and name in ("camera", "vision", "memory"):
                self._cancel_collect()
                self.trigger(ABORT)

    # --- conditions (named in the table; they only read) ------------------------------------------------

    def has_entity(self, event: EventData) -> bool:
        return event.kwargs.get("label") is not None

    def names_exhausted(self, event: EventData) -> bool:
        return self._attempts(event) >= self.config.max_name_attempts

    def must_confirm(self, event: EventData) -> bool:
        return self.config.confirm_labels

    def has_similar_known(self, event: EventData) -> bool:
        return self._similar_known(self._named(event)) is not None

    def no_object(self, event: EventData) -> bool:
        return not self._look().objects

    def ambiguous(self, event: EventData) -> bool:
        return self._look().focus is None

    def knows_nothing(self, event: EventData) -> bool:
        return not self._known()

    def unknown(self, event: EventData) -> bool:
        recognition = self.episode.recognition
        return recognition is None or recognition.label is None

    def confident(self, event: EventData) -> bool:
        recognition = self.episode.recognition
        return recognition is not None and recognition.confidence >= self.config.confident_recognition

    def choosing_for_learning(self, event: EventData) -> bool:
        return self.episode.purpose == CollectPurpose.LEARN

    def has_views(self, event: EventData) -> bool:
        return self.episode.kept_count > 0

    def still_waiting(self, event: EventData) -> bool:
        """Perception saw no object yet, but the user still has time to show it."""
        deadline = self.episode.deadline
        return deadline is not None and deadline - self.clock() >= MIN_LOOK_AGAIN_S

    def enough_views(self, event: EventData) -> bool:
        return self.episode.kept_count >= max(1, self.config.min_learn_views)

    def label_unknown(self, event: EventData) -> bool:
        return canonical(self._named(event), self._known()) is None

    def looks_like_another(self, event: EventData) -> bool:
        """The object being taught is recognised, surely, as another known object (issue 12)."""
        return self._look_alike() is not None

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

    # --- helpers ----------------------------------------------------------------------------------------

    def speak(self, key: str, slots: dict[str, Any]) -> None:
        """Say a row's template: the episode's label, known match and view count, unless the row says."""
        values: dict[str, Any] = {
            "label": self.episode.label,
            "known": self.episode.known_match,
            "count": self.episode.kept_count,
        }
        for name, value in slots.items():
            values[name] = getattr(self.episode, value.name) if isinstance(value, Field) else value
        self._say(key, **values)

    def _named(self, event: EventData) -> str | None:
        """The name an event is about: the one it carries, else the one the episode holds."""
        return event.kwargs.get("label") or self.episode.label

    def _attempts(self, event: EventData) -> int:
        """Failed naming attempts counting this event: an answer without a name, or a rejected name."""
        rejection = event.event.name == Intent.REJECT and event.state.name == CONFIRMING_LABEL
        failed = event.kwargs.get("label") is None or rejection
        return self.episode.name_attempts + int(failed)

    def _similar_known(self, label: str | None) -> str | None:
        """A known label semantically close to ``label`` (not one the user corrected); None if none."""
        known = self._known()
        if label is None or self.ports.similarity is None or canonical(label, known) is not None:
            return None
        candidates = {name: k.label for k in known for name in (k.label, *k.aliases)}
        corrected = set(self.episode.rejected)
        if self.episode.recognised not in (None, label):
            corrected.add(str(self.episode.recognised))
        for rejected in corrected:
            candidates.pop(rejected, None)
        match = most_similar(self.ports.similarity, label, candidates, self.config.alias_similarity)
        return candidates[match[0]] if match is not None else None

    def _look_alike(self) -> str | None:
        """The other known label the views being taught are surely recognised as, if any."""
        episode, recognition = self.episode, self.episode.recognition
        if recognition is None or recognition.label is None or episode.label is None:
            return None
        if recognition.confidence < self.config.doubt_recognition:
            return None
        known = self._known()
        seen = canonical(recognition.label, known)
        if seen is None or seen == canonical(episode.label, known) or seen in episode.rejected:
            return None
        return seen

    def _look(self) -> Scene:
        if self._scene is None:
            self._scene = self.ports.perception.scene()
        return self._scene

    def _known(self) -> list[KnownLabel]:
        return usable(self.ports.memory.labels())

    def _collect(
        self, purpose: CollectPurpose, n_views: int, timeout_s: float, object_id: str | None = None
    ) -> None:
        self._cancel_collect()
        self.episode.purpose = purpose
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
        recognition = self.episode.recognition
        if recognition is not None:
            details = {
                "recognised": recognition.label or "unknown",
                "confidence": f"{recognition.confidence:.3f}",
            }
        return StateChange(
            state=self.state,
            previous=previous,
            trigger=trigger,
            label=self.episode.label,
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
